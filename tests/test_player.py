"""The live player (tdbn.render.player): its HTTP protocol without a browser, then the page in headless Chromium.

API tests train a tiny model into a temporary folder (a few epochs through
``tdbn.experiments.stages``). The browser test needs a trained model (it checks that the pose
follows the click): it copies ``results/three_motions`` of the checkout if it is
complete and made with the current config, else trains it with
``snakemake results/three_motions/crbm.h5`` in a temporary workdir (what CI does:
``results/`` is not committed; the default training takes a few seconds).
"""

from __future__ import annotations

import http.client
import json
import os
import shutil
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from tdbn import artifacts
from tdbn.experiments import stages
from tdbn.hashing import config_sha256
from tdbn.models.trained import load_experiment
from tdbn.render.player import (
    PlayerError,
    PlayerModel,
    PlayerServer,
    Session,
    check_loopback,
    load_section,
    start_server,
)

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config.yaml"
STAGES = ("data", "hidden", "rbm", "crbm")
# walk_run sets its own RBM epochs, which beat the defaults
TINY = {"defaults": {"rbm": {"epochs": 20}, "crbm": {"epochs": 5}},
        "experiments": {"walk_run": {"rbm": {"epochs": 20}}}}


# ----------------------------------------------------------------------------- fixtures


def _train(workdir: Path, experiment: str, cmu_root: Path, overlay: Path) -> Path:
    """data -> rbm -> hidden -> crbm of one experiment into ``workdir/results/<experiment>``."""
    _, section = load_section(experiment, [CONFIG, overlay])
    base = workdir / "results" / experiment
    base.mkdir(parents=True)
    stages.preprocess(section, cmu_root, base / "data.h5")
    stages.train_rbm(section, base / "data.h5", base / "rbm.h5")
    stages.encode(section, base / "data.h5", base / "rbm.h5", base / "hidden.h5")
    stages.train_crbm(section, base / "data.h5", base / "hidden.h5", base / "crbm.h5")
    return workdir / "results"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, cmu_root):
    """Quickly trained models of three_motions and walk_run (few epochs), with their overlay."""
    workdir = tmp_path_factory.mktemp("player_tiny")
    overlay = workdir / "tiny.yaml"
    overlay.write_text(yaml.safe_dump(TINY))
    for experiment in ("three_motions", "walk_run"):
        results = _train(workdir, experiment, cmu_root, overlay)
    return results, [CONFIG, overlay]


@pytest.fixture(scope="module")
def tiny_model(tiny, cmu_root) -> PlayerModel:
    results, configs = tiny
    return PlayerModel.load("three_motions", results, configs)


@pytest.fixture()
def server(tiny_model):
    server, thread = start_server(tiny_model, "127.0.0.1", 0)
    yield server
    server.stop()
    thread.join(timeout=5)


def _consistent(base: Path, section: dict) -> bool:
    """All four artefacts made with ``section`` and each made from the others (not mid-rebuild)."""
    try:
        files = {name: artifacts.read_artifact(base / f"{name}.h5", name) for name in STAGES}
        load_experiment(base)  # the skeleton copy is there and matches
    except Exception:  # noqa: BLE001 (missing, half-written, old schema: train our own)
        return False
    if any(a.attrs.get("config_sha256") != config_sha256(section) for a in files.values()):
        return False
    sums = {name: artifacts.sha256_file(base / f"{name}.h5") for name in STAGES}
    for name, artifact in files.items():
        for recorded, digest in json.loads(artifact.attrs.get("inputs", "{}")).items():
            stem = Path(recorded).stem
            if recorded.endswith(".h5") and stem in sums and sums[stem] != digest:
                return False
    return True


@pytest.fixture(scope="module")
def chromium() -> str:
    """The Chromium binary, checked before any pipeline run: skip without it (fail under CI)."""
    from browser import chromium_or_skip

    return chromium_or_skip()


@pytest.fixture(scope="module")
def trained_results(tmp_path_factory, cmu_root) -> Path:
    """A ``results`` folder with a fully trained three_motions model (default config)."""
    _, section = load_section("three_motions", [CONFIG])
    target = tmp_path_factory.mktemp("player_trained")
    base = target / "results" / "three_motions"
    source = REPO / "results" / "three_motions"
    if _consistent(source, section):
        base.mkdir(parents=True)
        for name in STAGES:
            shutil.copy2(source / f"{name}.h5", base / f"{name}.h5")
        if (source / "skeleton.asf").is_file():
            shutil.copy2(source / "skeleton.asf", base / "skeleton.asf")
        if _consistent(base, section):
            print(f"\ntrained model: copied from {source}")
            return target / "results"
        shutil.rmtree(base)
    command = [sys.executable, "-m", "snakemake", "results/three_motions/crbm.h5", "-s", str(REPO / "Snakefile"),
               "-d", str(target), "--cores", "2", "--quiet", "all", "--configfile", str(CONFIG)]
    env = {**os.environ, "TDBN_CMU_ROOT": str(cmu_root),
           "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    start = time.monotonic()
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    if result.returncode != 0:
        raise AssertionError(f"snakemake failed:\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}")
    print(f"\ntrained model: snakemake results/three_motions/crbm.h5 in {time.monotonic() - start:.1f} s")
    return target / "results"


# ----------------------------------------------------------------------------- a small SSE client


class Stream:
    """``GET /stream`` read message by message."""

    def __init__(self, server_or_url, query: str = ""):
        if isinstance(server_or_url, str):
            host, port = server_or_url.split("//")[1].rstrip("/").rsplit(":", 1)
        else:
            host, port = server_or_url.server_address[:2]
        self.connection = http.client.HTTPConnection(host, int(port), timeout=10)
        self.connection.request("GET", "/stream" + query)
        self.sock = self.connection.sock  # http.client hands it to the response (Connection: close)
        self.response = self.connection.getresponse()
        assert self.response.status == 200, self.response.read()
        assert self.response.getheader("Content-Type").startswith("text/event-stream")
        event, data = self._message()
        assert event == "hello"
        self.hello = data
        self.session = data["session"]

    def _message(self) -> tuple[str, dict]:
        event, lines = "message", []
        while True:
            line = self.response.fp.readline()
            if not line:
                raise EOFError("the stream ended")
            line = line.decode().rstrip("\n")
            if not line:
                if lines:
                    return event, json.loads("\n".join(lines))
                continue
            field, _, value = line.partition(":")
            value = value[1:] if value.startswith(" ") else value
            if field == "event":
                event = value
            elif field == "data":
                lines.append(value)

    def frame(self) -> dict:
        return self._message()[1]

    def abort(self) -> None:
        """Go away without a goodbye: a TCP reset, as a killed browser tab."""
        sock = self.sock
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self.response.close()
        sock.close()

    def close(self) -> None:
        self.response.close()
        self.connection.close()


def post(server, body, content_type: str = "application/json", host: str | None = None):
    address, port = server.server_address[:2]
    connection = http.client.HTTPConnection(address, port, timeout=10)
    headers = {"Content-Type": content_type}
    if host:
        headers["Host"] = host
    connection.request("POST", "/control", body=json.dumps(body) if not isinstance(body, bytes) else body,
                       headers=headers)
    response = connection.getresponse()
    reply = json.loads(response.read() or b"{}")
    connection.close()
    return response.status, reply


def get_json(server, path: str):
    address, port = server.server_address[:2]
    connection = http.client.HTTPConnection(address, port, timeout=10)
    connection.request("GET", path)
    response = connection.getresponse()
    body = response.read()
    connection.close()
    return response.status, (json.loads(body) if body and "json" in response.getheader("Content-Type", "") else body)


def wait_until(predicate, timeout: float = 5.0, interval: float = 0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    return predicate()


# ----------------------------------------------------------------------------- API tests


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "10.0.0.1", "::", "2001:db8::1", "example.org", ""])
def test_non_loopback_host_refused(host, tiny_model):
    with pytest.raises(PlayerError, match="loopback"):
        check_loopback(host)
    with pytest.raises(PlayerError, match="loopback"):
        PlayerServer(tiny_model, host, 0)


def test_loopback_hosts_accepted():
    assert check_loopback("127.0.0.1") == "127.0.0.1"
    assert check_loopback("localhost") == "127.0.0.1"
    assert check_loopback("127.0.0.2") == "127.0.0.2"
    assert check_loopback("::1") == "::1"


def test_command_refuses_non_loopback_host(capsys):
    from tdbn.cli.player import main

    assert main(["--experiment", "three_motions", "--host", "0.0.0.0", "--port", "0"]) == 1
    assert "not a loopback address" in capsys.readouterr().err


def test_session_applies_a_control_from_the_next_frame(tiny_model):
    session = Session(tiny_model, tiny_model.default_control())
    frames = [session.next_frame() for _ in range(3)]
    assert all(f["control"] == {"motion": "walk"} and f["control_id"] == 0 for f in frames)
    assert [f["frame"] for f in frames] == [0, 1, 2]
    session.submit({"motion": "run", "id": 5}, time.perf_counter())
    changed = session.next_frame()
    assert changed["frame"] == 3 and changed["changed"]
    assert changed["control"] == {"motion": "run"} and changed["control_id"] == 5
    assert changed["control_latency_ms"] is not None and changed["control_latency_ms"] >= 0
    after = session.next_frame()
    assert after["control"] == {"motion": "run"} and not after["changed"]
    assert len(changed["joints"]) == len(tiny_model.joint_names)
    assert changed["label"] in tiny_model.clip_names


def test_session_generates_in_the_configs_precision(tiny_model):
    """The player runs the generator as the scenarios do: generate.precision (float32 shipped)."""
    import dataclasses

    assert tiny_model.precision == "float32"
    control = tiny_model.default_control()
    single = tiny_model.new_generator(control)
    double = dataclasses.replace(tiny_model, precision="float64").new_generator(control)
    assert (single.precision, double.precision) == ("float32", "float64")
    vector = tiny_model.control_vector(control)
    hidden_single, _ = single.step(vector)
    hidden_double, _ = double.step(vector)
    np.testing.assert_allclose(hidden_single, hidden_double, rtol=0, atol=1e-5)


def test_session_reaches_a_new_control_over_the_onset(tiny_model):
    """With generate.control_onset_seconds the control moves linearly to the one asked for, as
    the scenarios' does; a request during the onset starts from where the control had come."""
    import dataclasses

    assert tiny_model.onset_frames == 20  # three_motions' 0.5 s at 40 fps, from the config
    model = dataclasses.replace(tiny_model, onset_frames=4)
    session = Session(model, model.default_control())
    walk, bend, run = (model.control_vector({"motion": m}) for m in ("walk", "bend", "run"))
    assert session.next_frame()["control_reached"] == 1.0
    np.testing.assert_array_equal(session.applied, walk)
    session.submit({"motion": "bend"}, time.perf_counter())
    reached = [session.next_frame()["control_reached"] for _ in range(2)]
    assert reached == [0.25, 0.5]
    np.testing.assert_allclose(session.applied, 0.5 * walk + 0.5 * bend)
    middle = session.applied
    session.submit({"motion": "run"}, time.perf_counter())
    frames = [session.next_frame() for _ in range(5)]
    assert [f["control_reached"] for f in frames] == [0.25, 0.5, 0.75, 1.0, 1.0]
    assert all(f["control"] == {"motion": "run"} for f in frames)
    np.testing.assert_array_equal(session.applied, run)
    # the thesis's step (no onset): the next frame has the control asked for
    model = dataclasses.replace(tiny_model, onset_frames=0)
    session = Session(model, model.default_control())
    session.submit({"motion": "bend"}, time.perf_counter())
    assert session.next_frame()["control_reached"] == 1.0
    np.testing.assert_array_equal(session.applied, bend)
    assert not np.array_equal(middle, bend)


def test_control_post_changes_the_control_of_the_next_frame(server):
    stream = Stream(server)
    try:
        assert stream.hello["control"] == {"motion": "walk"}
        before = [stream.frame() for _ in range(5)]
        assert all(f["control"] == {"motion": "walk"} for f in before)
        session = server.sessions[stream.session]
        generated = session.frame  # frames generated when the POST is sent
        status, reply = post(server, {"session": stream.session, "motion": "run", "id": 7})
        assert status == 200 and reply["ok"] and reply["control"] == {"motion": "run"} and reply["id"] == 7
        frames = [stream.frame() for _ in range(int(server.model.fps))]  # the next second
        first = next(f for f in frames if f["control_id"] == 7)
        # The first frame generated after the POST (one more if one was being generated as it came in).
        assert first["frame"] in (generated, generated + 1, generated + 2), (first["frame"], generated)
        assert first["changed"] and first["control"] == {"motion": "run"}
        later = [f for f in frames if f["frame"] > first["frame"]]
        assert later and all(f["control"] == {"motion": "run"} and not f["changed"] for f in later)
        assert all(f["control"] == {"motion": "walk"} for f in frames if f["frame"] < first["frame"])
        latency = first["control_latency_ms"]
        print(f"\ncontrol POST arrival -> first frame generated with it: {latency:.1f} ms "
              f"(frame {first['frame']}, {first['compute_ms']:.1f} ms to compute the frame)")
        assert 0 <= latency < 250
        stats = get_json(server, "/stats")[1]
        assert stats["latency_ms"]["count"] >= 1 and stats["sessions"] == 1
    finally:
        stream.close()


def test_stream_runs_at_the_model_rate(server):
    stream = Stream(server)
    try:
        stream.frame()
        start = time.perf_counter()
        frames = [stream.frame() for _ in range(40)]
        elapsed = time.perf_counter() - start
        assert [f["frame"] for f in frames] == list(range(frames[0]["frame"], frames[0]["frame"] + 40))
        assert 0.8 <= elapsed <= 1.6, f"40 frames took {elapsed:.2f} s, expected about 1 s at 40 fps"
        assert all(abs(f["t"] - f["frame"] / 40.0) < 1e-9 for f in frames)
    finally:
        stream.close()


def test_client_disconnect_leaves_the_server_serving(server, capfd):
    for goodbye in ("abort", "close"):
        stream = Stream(server)
        for _ in range(3):
            stream.frame()
        assert server.stats()["sessions"] == 1
        getattr(stream, goodbye)()
        # the generator (the stream's thread) ends once a write fails
        assert wait_until(lambda: server.stats()["sessions"] == 0, timeout=5), server.stats()
        status, _ = post(server, {"session": stream.session, "motion": "run"})
        assert status == 404  # that session is gone
    # new pages are served
    status, page = get_json(server, "/")
    assert status == 200 and b"tdbn live player" in page
    stream = Stream(server)
    try:
        assert stream.frame()["frame"] == 0  # a new generator
    finally:
        stream.close()
    assert server.stats()["sessions_served"] == 3
    assert "Traceback" not in capfd.readouterr().err


def test_one_generator_per_connection(server):
    first, second = Stream(server), Stream(server)
    try:
        assert first.session != second.session
        post(server, {"session": first.session, "motion": "bend", "id": 1})
        a = [first.frame() for _ in range(20)]
        b = [second.frame() for _ in range(20)]
        assert any(f["control"] == {"motion": "bend"} for f in a)
        assert all(f["control"] == {"motion": "walk"} for f in b)
        assert server.stats()["sessions"] == 2
    finally:
        first.close()
        second.close()


def test_bad_requests_are_refused(server):
    stream = Stream(server)
    try:
        session = stream.session
        assert post(server, {"session": "nope", "motion": "run"})[0] == 404
        status, reply = post(server, {"session": session, "motion": "fly"})
        assert status == 400 and "unknown motion" in reply["error"]
        assert post(server, {"session": session, "level": 0.5})[0] == 400  # one-hot takes no level
        assert post(server, {"session": session, "motion": "run"}, content_type="text/plain")[0] == 415
        assert post(server, b"not json")[0] == 400
        assert post(server, {"session": session, "motion": "run"}, host="evil.example:80")[0] == 403
        assert get_json(server, "/nothing")[0] == 404
        assert all(stream.frame()["control"] == {"motion": "walk"} for _ in range(3))
    finally:
        stream.close()


def test_config_describes_the_experiment(server, tiny_model):
    status, config = get_json(server, "/config")
    assert status == 200
    assert config["experiment"] == "three_motions" and config["motions"] == ["walk", "bend", "run"]
    assert config["scheme"] == "one_hot" and config["fps"] == 40.0 and config["start"] == {"motion": "walk"}
    n = len(config["joints"])
    assert all(0 <= a < n and 0 <= b < n and c in (0, 1, 2) for a, b, c in config["segments"])
    assert len(config["segments"]) == n - 1  # every bone once
    bounds = config["bounds"]
    assert bounds["z_min"] < bounds["z_max"] and bounds["y_min"] <= bounds["ground"] < bounds["y_max"]


def test_gait_experiment_takes_a_level(tiny, cmu_root):
    results, configs = tiny
    model = PlayerModel.load("walk_run", results, configs)
    assert model.describe()["levels"] == {"walk": 0.0, "run": 1.0}
    session = Session(model, model.default_control())
    assert session.next_frame()["control"] == {"motion": "walk", "level": 0.0}
    session.submit({"level": 0.35}, time.perf_counter())
    frame = session.next_frame()
    assert frame["control"] == {"motion": None, "level": 0.35}
    np.testing.assert_allclose(session.vector, 0.35)
    session.submit({"motion": "run"}, time.perf_counter())
    assert session.next_frame()["control"] == {"motion": "run", "level": 1.0}
    for bad in ({"level": 1.5}, {"level": "fast"}, {"motion": "bend"}, {}):
        with pytest.raises(ValueError):
            session.submit(bad, time.perf_counter())
    stream_server, thread = start_server(model, "127.0.0.1", 0)
    try:
        stream = Stream(stream_server, "?level=0.8")
        assert stream.frame()["control"] == {"motion": None, "level": 0.8}
        stream.close()
    finally:
        stream_server.stop()
        thread.join(timeout=5)


# ----------------------------------------------------------------------------- in Chromium


class PlayerProcess:
    """``python -m tdbn.cli.player`` on a free loopback port.

    Run as after the README's first command: without ``TDBN_CMU_ROOT`` and in a folder
    with no ``data/cmu``, so the skeleton can only come from what the pipeline wrote.
    """

    def __init__(self, results: Path, experiment: str = "three_motions", configs=(CONFIG,)):
        env = {key: value for key, value in os.environ.items() if key != "TDBN_CMU_ROOT"}
        env["PYTHONUNBUFFERED"] = "1"
        self.process = subprocess.Popen(
            [sys.executable, "-m", "tdbn.cli.player", "--experiment", experiment, "--results", str(results),
             "--port", "0", "--configfile", *map(str, configs)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=results.parent,
        )
        self.url = None
        lines = []
        timer = threading.Timer(60, self.process.kill)
        timer.start()
        try:
            for line in self.process.stdout:
                lines.append(line)
                if "serving" in line and "http://" in line:
                    self.url = line.split(" at ", 1)[1].split()[0]
                    break
        finally:
            timer.cancel()
        if self.url is None:
            raise AssertionError(f"the player did not start:\n{''.join(lines)}\n{self.process.stderr.read()}")

    def stats(self) -> dict:
        host, port = self.url.split("//")[1].rstrip("/").rsplit(":", 1)
        connection = http.client.HTTPConnection(host, int(port), timeout=5)
        connection.request("GET", "/stats")
        stats = json.loads(connection.getresponse().read())
        connection.close()
        return stats

    def stop(self) -> str:
        self.process.terminate()  # our own child, by its pid
        try:
            _, err = self.process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            _, err = self.process.communicate(timeout=10)
        return err


def _labels_after(history: list[dict], t0: float, t1: float) -> list[dict]:
    return [h for h in history if t0 <= h["t"] <= t1]


@pytest.mark.slow
def test_player_in_chromium(chromium, trained_results, cmu_root, tmp_path):
    from browser import Browser
    player = PlayerProcess(trained_results)
    try:
        with Browser(tmp_path, chromium) as browser:
            page = browser.new_page()
            page.navigate(player.url)
            page.wait_for("window.tdbnPlayer && tdbnPlayer.session && tdbnPlayer.frames > 5", timeout=15)
            assert page.evaluate("document.title") == "tdbn live player: three_motions"
            buttons = page.evaluate("Array.from(document.querySelectorAll('#controls button')).map(b => b.textContent)")
            assert buttons == ["walk", "bend", "run"]

            clicks = []

            def click(motion: str) -> dict:
                n = page.evaluate("tdbnPlayer.nextId")
                page.click(f"#motion-{motion}")
                effect = page.wait_for(f"tdbnPlayer.effects.find(e => e.id === {n})", timeout=5)
                assert effect["control"] == {"motion": motion}
                click_t = page.evaluate(f"tdbnPlayer.clicks[{n}].t")
                clicks.append((motion, effect["click_to_effect_ms"], effect["server_latency_ms"]))
                return {**effect, "t": click_t}

            # Start walking: a second of walk.
            walk = click("walk")
            time.sleep(1.0)
            history = page.evaluate("tdbnPlayer.history")
            walking = _labels_after(history, walk["t"] + 200, walk["t"] + 1000)
            assert walking and all(h["motion"] == "walk" for h in walking)
            assert sum(h["label"] == "walk" for h in walking) >= 0.8 * len(walking), walking

            # Click run: within one second the pose is nearest to the running clip.
            run = click("run")
            page.wait_for(f"tdbnPlayer.history.length && tdbnPlayer.history.at(-1).t > {run['t'] + 1000}",
                          timeout=5)
            history = page.evaluate("tdbnPlayer.history")
            after = _labels_after(history, run["t"], run["t"] + 1000)
            first_run = next((h for h in after if h["label"] == "run"), None)
            assert first_run is not None, [h["label"] for h in after]
            label_delay = first_run["t"] - run["t"]
            assert label_delay <= 1000
            assert after[-1]["label"] == "run" and after[-1]["motion"] == "run", after[-1]

            # A few more choices, to measure click -> effect.
            for motion in ("bend", "run", "walk", "run", "bend", "walk"):
                click(motion)
                time.sleep(0.3)

            # The canvas shows a figure and the page shows the latency.
            drawn = page.evaluate(
                "(() => { const c = document.getElementById('figure'); const d = c.getContext('2d')"
                ".getImageData(0, 0, c.width, c.height).data; let n = 0;"
                " for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0) n++; return n; })()")
            assert drawn > 500
            assert page.evaluate("document.getElementById('latency').textContent").endswith("ms")
            assert page.evaluate("document.getElementById('effect').textContent").endswith("ms")
            assert page.console_errors == []

            effects = [c[1] for c in clicks]
            server = [c[2] for c in clicks]
            print(f"\nclick -> first frame with the new control shown in the page: median "
                  f"{statistics.median(effects):.1f} ms, max {max(effects):.1f} ms over {len(effects)} clicks "
                  f"(target <= 50 ms): {', '.join(f'{m} {e:.1f}' for m, e, _ in clicks)}")
            print(f"control POST arrival -> frame generated (server): median {statistics.median(server):.1f} ms, "
                  f"max {max(server):.1f} ms")
            print(f"click run -> first frame nearest to the running clip: {label_delay:.1f} ms (limit 1000 ms)")
            assert statistics.median(effects) <= 50, clicks
            assert max(effects) <= 250, clicks

            # The browser goes away: the generator ends and the server keeps serving.
            assert player.stats()["sessions"] == 1
            browser.send("Target.closeTarget", {"targetId": page.target})
            assert wait_until(lambda: player.stats()["sessions"] == 0, timeout=5)
            second = browser.new_page()
            second.navigate(player.url)
            second.wait_for("window.tdbnPlayer && tdbnPlayer.frames > 3", timeout=15)
            assert second.console_errors == []
    finally:
        err = player.stop()
    assert "Traceback" not in err, err


@pytest.mark.slow
def test_gait_player_in_chromium(chromium, tiny, cmu_root, tmp_path):
    """walk_run: walk and run buttons and a slider for g; a click on the slider sets g from the next frame."""
    from browser import Browser

    results, configs = tiny
    player = PlayerProcess(results, "walk_run", configs)
    try:
        with Browser(tmp_path, chromium) as browser:
            page = browser.new_page()
            page.navigate(player.url)
            page.wait_for("window.tdbnPlayer && tdbnPlayer.session && tdbnPlayer.frames > 3", timeout=15)
            assert page.evaluate("Array.from(document.querySelectorAll('#controls button'))"
                                 ".map(b => b.textContent)") == ["walk", "run"]
            assert page.evaluate("document.getElementById('gait').hidden") is False
            assert page.evaluate("tdbnPlayer.last.control") == {"motion": "walk", "level": 0.0}
            # a real click at 70 % of the slider's track
            x, y, width = page.evaluate("(() => { const r = document.getElementById('level')"
                                        ".getBoundingClientRect(); return [r.left, r.top + r.height / 2, r.width]; })()")
            for kind in ("mousePressed", "mouseReleased"):
                page.send("Input.dispatchMouseEvent", {"type": kind, "x": x + 0.7 * width, "y": y,
                                                       "button": "left", "clickCount": 1})
            value = float(page.wait_for("tdbnPlayer.effects.length && document.getElementById('level').value",
                                        timeout=5))
            assert 0.55 <= value <= 0.85, value
            level = page.wait_for("tdbnPlayer.last.control.level !== 0 && tdbnPlayer.last.control.level", timeout=5)
            assert level == pytest.approx(value, abs=0.011)
            assert page.evaluate("tdbnPlayer.last.control.motion") is None
            page.click("#motion-run")
            page.wait_for("tdbnPlayer.last.control.motion === 'run'", timeout=5)
            assert page.evaluate("tdbnPlayer.last.control.level") == 1.0
            assert float(page.evaluate("document.getElementById('level').value")) == 1.0
            assert page.console_errors == []
    finally:
        err = player.stop()
    assert "Traceback" not in err, err


# ----------------------------------------------------------------------------- the skeleton the pipeline wrote


def test_trained_experiment_carries_its_skeleton_and_root(tiny, cmu_root):
    """data.h5 names the ASF copied beside it and the held root: the CMU files are not needed again."""
    from tdbn.motion.acclaim import read_asf
    from tdbn.motion.dataset import root_pose_from_clips

    results, configs = tiny
    base = results / "three_motions"
    trained = load_experiment(base)
    assert trained.data.attrs["skeleton"] == "skeleton.asf"
    assert trained.skeleton_path == base / "skeleton.asf"
    asf = cmu_root / "subjects" / "02" / "02.asf"
    assert (base / "skeleton.asf").read_bytes() == asf.read_bytes()
    assert trained.skeleton.channels() == read_asf(asf).channels()
    _, section = load_section("three_motions", configs)
    expected = root_pose_from_clips(cmu_root, section["clips"], fps=section["fps"])
    assert trained.root_pose.height == expected.height
    assert trained.root_pose.rotation == expected.rotation


def _copy_experiment(source: Path, target: Path, skip=()) -> Path:
    target.mkdir(parents=True)
    for path in source.iterdir():
        if path.is_file() and path.name not in skip:
            shutil.copy2(path, target / path.name)
    return target


def test_play_without_the_skeleton_copy_says_what_to_rerun(tiny, tmp_path):
    results, configs = tiny
    base = _copy_experiment(results / "three_motions", tmp_path / "results" / "three_motions", {"skeleton.asf"})
    with pytest.raises(artifacts.ArtifactError, match=r"skeleton\.asf: missing.*--forcerun preprocess"):
        load_experiment(base)
    env = {key: value for key, value in os.environ.items() if key != "TDBN_CMU_ROOT"}
    result = subprocess.run([sys.executable, "-m", "tdbn", "play", "--experiment", "three_motions", "--results",
                             str(tmp_path / "results"), "--port", "0", "--configfile", *map(str, configs)],
                            capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert result.returncode == 1
    assert result.stderr.startswith("error: ") and "skeleton.asf: missing" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    (base / "skeleton.asf").write_text("# not the copy data.h5 records\n")
    with pytest.raises(artifacts.ArtifactError, match="SHA-256"):
        load_experiment(base)


def _generated_away_from_cmu(tiny, experiment: str, scenario: str, tmp_path: Path, monkeypatch):
    """(results/<experiment>, a generated scenario) of the tiny models, then TDBN_CMU_ROOT unset, cwd elsewhere."""
    results, configs = tiny
    base = results / experiment
    _, section = load_section(experiment, configs)
    generated = tmp_path / f"{scenario}.h5"
    stages.generate(section, scenario, base / "data.h5", base / "rbm.h5", base / "hidden.h5",
                    base / "crbm.h5", generated)
    monkeypatch.delenv("TDBN_CMU_ROOT", raising=False)
    monkeypatch.chdir(tmp_path)
    return base, generated


def test_export_of_a_trained_experiment_needs_no_cmu_files(tiny, tmp_path, monkeypatch):
    """``export --generated G --data data.h5`` alone: skeleton and root from what the pipeline wrote."""
    from tdbn.cli import main
    from tdbn.motion.acclaim import read_amc, read_asf

    base, generated = _generated_away_from_cmu(tiny, "three_motions", "bend_hold", tmp_path, monkeypatch)
    amc = tmp_path / "bend_hold.amc"
    assert main(["export", "--generated", str(generated), "--data", str(base / "data.h5"), "--amc", str(amc),
                 "--bvh", str(tmp_path / "bend_hold.bvh")]) == 0
    trained = load_experiment(base)
    assert amc.with_suffix(".asf").read_bytes() == (base / "skeleton.asf").read_bytes()
    skeleton = read_asf(amc.with_suffix(".asf"))
    back = read_amc(amc, skeleton)
    # the recorded tilt, and every frame's lowest foot joint on the ground (root: none)
    from tdbn.motion.root import lowest_foot_heights

    np.testing.assert_allclose(back.root[:, 3:], np.broadcast_to(trained.root_pose.rotation, back.root[:, 3:].shape))
    joints = trained.channels
    np.testing.assert_allclose(lowest_foot_heights(skeleton, joints, back.angles(joints), back.root), 0.0, atol=1e-6)


def test_figures_of_a_trained_experiment_need_no_cmu_files(tiny, tmp_path, monkeypatch):
    from tdbn.cli import main

    base, generated = _generated_away_from_cmu(tiny, "walk_run", "walk_to_run", tmp_path, monkeypatch)
    assert main(["figures", "--data", str(base), "--generated", str(generated), "--output",
                 str(tmp_path / "figures")]) == 0
    assert (tmp_path / "figures" / "fig5_5.png").stat().st_size > 10_000
