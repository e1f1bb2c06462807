"""The whole DAG through Snakemake on the smoke overlay: contract, provenance,
reproducibility, interrupted and diverging stages."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from tdbn import artifacts
from tdbn.experiments.config import experiment_section
from tdbn.experiments.cells import stage_keys

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "tests" / "config" / "smoke.yaml"
STAGE_OF = {"data.h5": "data", "rbm.h5": "rbm", "hidden.h5": "hidden", "crbm.h5": "crbm"}

pytestmark = pytest.mark.slow


def snakemake_command(workdir: Path, *targets: str, config: tuple[str, ...] = (),
                      overlays: tuple[Path, ...] = (), profile: Path | None = None,
                      timeout: int = 600) -> list[str]:
    """The command that runs the real Snakefile in ``workdir`` over config.yaml + the smoke
    overlay (+ ``overlays``), through ``profile`` if given. It is ended by SIGINT after
    ``timeout`` seconds: Snakemake answers SIGTERM by waiting for its running jobs, SIGINT
    by cancelling them (SLURM jobs too)."""
    command = [
        "timeout", "-s", "INT", str(timeout),
        sys.executable, "-m", "snakemake", *(targets or ("all",)), "-s", str(REPO / "Snakefile"),
        "-d", str(workdir), "--cores", "2", "--quiet", "all",
        "--configfile", str(REPO / "config.yaml"), str(SMOKE), *map(str, overlays),
    ]
    if profile is not None:
        command += ["--profile", str(profile)]
    if config:
        command += ["--config", *config]
    return command


def snakemake_env(cmu_root: Path) -> dict[str, str]:
    """The environment of a Snakemake run: the CMU root, this venv's python first on PATH."""
    return {**os.environ, "TDBN_CMU_ROOT": str(cmu_root), "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}


def snakemake(workdir: Path, cmu_root: Path, *targets: str, config: tuple[str, ...] = (),
              overlays: tuple[Path, ...] = (), check: bool = True, profile: Path | None = None,
              timeout: int = 600) -> subprocess.CompletedProcess:
    """Run :func:`snakemake_command` to the end; with ``check``, fail on a non-zero exit."""
    command = snakemake_command(workdir, *targets, config=config, overlays=overlays, profile=profile, timeout=timeout)
    result = subprocess.run(command, env=snakemake_env(cmu_root), capture_output=True, text=True, timeout=timeout + 60)
    if check and result.returncode != 0:
        raise AssertionError(f"snakemake failed ({result.returncode}):\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}")
    return result


def smoke_config() -> dict:
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    overlay = yaml.safe_load(SMOKE.read_text())

    def merge(base, extra):
        for key, value in extra.items():
            if isinstance(value, dict) and isinstance(base.get(key), dict):
                merge(base[key], value)
            else:
                base[key] = value

    merge(config, overlay)
    return config


@pytest.fixture(scope="module")
def smoke_runs(smoke_dag, tmp_path_factory, cmu_root) -> tuple[Path, Path]:
    """Two independent runs of the smoke DAG with the same config and seed (the first is the session's)."""
    second = tmp_path_factory.mktemp("smoke2")
    snakemake(second, cmu_root)
    return smoke_dag, second


def h5_files(workdir: Path) -> list[Path]:
    return sorted((workdir / "results").rglob("*.h5"))


def test_every_artefact_keeps_the_contract(smoke_runs):
    workdir = smoke_runs[0]
    config = smoke_config()
    for experiment, spec in config["experiments"].items():
        base = workdir / "results" / experiment
        keys = stage_keys(experiment_section(config, experiment))
        for name, stage in STAGE_OF.items():
            artifact = artifacts.read_artifact(base / name, stage)  # raises on any departure
            assert artifact.attrs["package_version"]
            assert artifact.attrs["settings_sha256"] == keys[name]  # the stage key its rule reruns on
        data = artifacts.read_artifact(base / "data.h5", "data")
        rbm = artifacts.read_artifact(base / "rbm.h5", "rbm")
        hidden = artifacts.read_artifact(base / "hidden.h5", "hidden")
        crbm = artifacts.read_artifact(base / "crbm.h5", "crbm")
        T = data["angles"].shape[0]
        D = 56 + (6 if spec.get("root") == "velocity" else 0)  # root: velocity adds root.forward ... root.roll
        assert data["angles"].shape == data["normalized"].shape == (T, D)
        assert rbm["weights"].shape == rbm["mask"].shape == (D, 150)
        assert np.all(rbm["weights"][~rbm["mask"]] == 0)
        assert hidden["hidden"].shape == (T, 150)
        K2 = crbm["weights"].shape[1]
        order = spec.get("crbm", {}).get("order", config["defaults"]["crbm"]["order"])
        assert crbm["autoregressive"].shape == (order, 150, 150)
        assert K2 == spec.get("crbm", {}).get("hidden", config["defaults"]["crbm"]["hidden"])
        assert crbm["hidden_bias"].shape == (K2,)
        K = data["control"].shape[1]
        assert K == (0 if spec["control"]["scheme"] == "none" else K2)
        for scenario, scenario_spec in spec["scenarios"].items():
            generated = artifacts.read_artifact(base / "generated" / f"{scenario}.h5", "generated")
            R, T_gen, H = generated["hidden"].shape
            assert H == 150 and generated["angles"].shape == (R, T_gen, D)
            assert generated["control"].shape == (R, T_gen, K)
            assert json.loads(generated.attrs["scenario"])["name"] == scenario
            assert generated.attrs["settings_sha256"] == keys[f"generated/{scenario}.h5"]
            assert generated.attrs["mode"] in ("mean_field", "stochastic")
            assert R == scenario_spec.get("runs", R)


def test_provenance_chain(smoke_runs):
    workdir = smoke_runs[0]
    expected = {
        "data.h5": {"02.asf"}, "rbm.h5": {"data.h5"}, "hidden.h5": {"data.h5", "rbm.h5"},
        "crbm.h5": {"data.h5", "hidden.h5"},
    }
    for path in h5_files(workdir):
        artifact = artifacts.read_artifact(path)
        inputs = artifact.inputs
        assert inputs, f"{path} records no inputs"
        names = {Path(p).name for p in inputs}
        if path.name in expected:
            assert expected[path.name] <= names, (path, names)
        elif path.parent.name == "generated":
            assert names == {"data.h5", "rbm.h5", "hidden.h5", "crbm.h5"}
        elif path.parent.parent.name == "fill":
            assert names == {"data.h5", "hidden.h5", "rbm.h5", "crbm.h5", "02.asf", "02_02.amc"}, (path, names)
        for input_path, digest in inputs.items():
            resolved = Path(input_path) if Path(input_path).is_absolute() else workdir / input_path
            assert artifacts.sha256_file(resolved) == digest, f"{path}: input {input_path} changed"


def assert_same_artefacts(first: Path, second: Path) -> list[Path]:
    """Every HDF5 artefact of run ``first`` is in run ``second`` with byte-identical datasets
    and the same provenance but for the creation time; returns the files compared."""
    files = h5_files(first)
    assert [path.relative_to(first) for path in files] == [path.relative_to(second) for path in h5_files(second)]
    for path in files:
        other = second / path.relative_to(first)
        a, b = artifacts.read_artifact(path), artifacts.read_artifact(other)
        assert a.datasets.keys() == b.datasets.keys()
        for name in a.datasets:
            assert a[name].dtype == b[name].dtype and a[name].shape == b[name].shape
            assert a[name].tobytes() == b[name].tobytes(), f"{path}:{name} differs between {first} and {second}"
        for key in a.attrs.keys() - {"created_utc", "inputs"}:
            assert a.attrs[key] == b.attrs[key], f"{path}: attribute {key} differs"
        # the same inputs; their sums differ only through the inputs' own creation times
        assert a.inputs.keys() == b.inputs.keys()
    return files


def test_same_config_and_seed_give_identical_datasets(smoke_runs):
    assert len(assert_same_artefacts(*smoke_runs)) >= 20


def planned_jobs(workdir: Path, cmu_root: Path, target: str, overlay: dict | None = None,
                 overlay_dir: Path | None = None) -> dict[str, int]:
    """rule -> count of the jobs ``snakemake -n <target>`` plans in ``workdir`` (with ``overlay``,
    written to ``overlay_dir``)."""
    overlays = ()
    if overlay is not None:
        path = overlay_dir / "overlay.yaml"
        path.write_text(yaml.safe_dump(overlay))
        overlays = (path,)
    command = [arg for arg in snakemake_command(workdir, target, overlays=overlays) if arg not in ("--quiet", "all")]
    result = subprocess.run([*command, "-n"], env=snakemake_env(cmu_root), capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    output = result.stdout + result.stderr
    if "Nothing to be done" in output:
        return {}
    table = output.split("Job stats:")[1].split("\n\n")[0].splitlines()[3:]  # after the header lines
    jobs = dict(line.split() for line in table if line.strip())
    jobs.pop("total")
    return {rule: int(count) for rule, count in jobs.items()}


def test_a_setting_reruns_only_the_stages_it_makes(smoke_runs, cmu_root, tmp_path):
    """Each stage's rerun trigger is the SHA-256 of the settings that make its artefact
    (stage_keys), not the whole experiment section."""
    workdir, target = smoke_runs[0], "results/three_motions/metrics"
    assert planned_jobs(workdir, cmu_root, target) == {}
    hold = {"experiments": {"three_motions": {"scenarios": {"bend_hold": {
        "schedule": [{"hold": "walk", "seconds": 1}, {"hold": "bend", "seconds": 2}]}}}}}
    assert planned_jobs(workdir, cmu_root, target, hold, tmp_path) == {"generate": 1, "analyse": 1}
    # the whole DAG: that scenario's GIF and exports, and the experiment's figures (the
    # periodic amplitudes' one drawn from the metrics)
    assert planned_jobs(workdir, cmu_root, "all", hold, tmp_path) == {
        "generate": 1, "analyse": 1, "animate": 1, "export_motion": 1, "figures_three_motions": 1,
        "periodic_amplitude_figure": 1, "all": 1}
    epochs = {"experiments": {"three_motions": {"crbm": {"epochs": 6}}}}
    assert planned_jobs(workdir, cmu_root, target, epochs, tmp_path) == {"train_crbm": 1, "generate": 7, "analyse": 1}
    rbm = {"defaults": {"rbm": {"epochs": 21}}}
    assert planned_jobs(workdir, cmu_root, target, rbm, tmp_path) == {
        "train_rbm": 1, "encode": 1, "train_crbm": 1, "generate": 7, "analyse": 1}


def test_stale_lists_what_a_setting_changed_in_copied_results_and_remove_lets_snakemake_rebuild_it(
        smoke_dag, cmu_root, tmp_path):
    """Results copied from another checkout have no Snakemake metadata, so its params trigger
    cannot see a changed setting: `tdbn stale` finds the files by their settings_sha256."""
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(smoke_dag / "results", copy / "results", symlinks=True)
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text(yaml.safe_dump({"experiments": {"three_motions": {"crbm": {"epochs": 6}}}}))

    def stale(*overlays: Path, remove: bool = False) -> list[str]:
        result = subprocess.run(
            [sys.executable, "-m", "tdbn", "stale", "--configfile", str(REPO / "config.yaml"), str(SMOKE),
             *map(str, overlays), "--directory", str(copy), *(["--remove"] if remove else [])],
            capture_output=True, text=True, timeout=300, check=True)
        return result.stdout.splitlines()

    assert stale() == ["no stale result files: every artefact present matches the config"]
    lines = stale(overlay)
    cell = copy / "results" / "three_motions"
    scenarios = smoke_config()["experiments"]["three_motions"]["scenarios"]
    expected = {cell / "crbm.h5", cell / "metrics", *(cell / "generated" / f"{s}.h5" for s in scenarios)}
    assert {Path(line.split(": ")[0]) for line in lines[:-1]} == expected
    assert lines[-1].startswith(f"{len(expected)} stale result files")
    assert stale(overlay, remove=True)[-1].startswith(f"removed {len(expected)}")
    assert not any(path.exists() for path in expected)
    assert (cell / "rbm.h5").exists() and (copy / "results" / "walk" / "metrics").exists()
    assert planned_jobs(copy, cmu_root, "results/three_motions/metrics", {
        "experiments": {"three_motions": {"crbm": {"epochs": 6}}}}, tmp_path) == {
        "train_crbm": 1, "generate": len(scenarios), "analyse": 1}


def test_different_seeds_give_different_weights(smoke_runs, cmu_root, tmp_path):
    snakemake(tmp_path, cmu_root, "results/walk/crbm.h5", config=("seed=1",))
    ours = artifacts.read_artifact(smoke_runs[0] / "results/walk/rbm.h5", "rbm")
    theirs = artifacts.read_artifact(tmp_path / "results/walk/rbm.h5", "rbm")
    assert not np.array_equal(ours["weights"], theirs["weights"])
    assert ours.attrs["config_sha256"] != theirs.attrs["config_sha256"]


def test_stage_killed_while_writing_leaves_nothing_and_is_remade(cmu_root, tmp_path):
    """SIGKILL, then SIGTERM, a real generate stage while its artefact is being written."""
    snakemake(tmp_path, cmu_root, "results/walk_run/crbm.h5")
    section = json.loads(subprocess.run(
        [sys.executable, "-c", (
            "import json,sys,yaml; from tdbn.experiments.config import experiment_section, validate_config;"
            "c=yaml.safe_load(open(sys.argv[1])); print(json.dumps(experiment_section(c,'walk_run')))"
        ), str(REPO / "config.yaml")], capture_output=True, text=True, check=True).stdout)
    # a big sweep, so that writing takes long enough to be caught in the act
    section["scenarios"]["big_sweep"] = {"seconds": 60, "sweep": {"levels": {"start": 0, "stop": 1, "num": 40},
                                                                   "starts": ["walk", "run"]}}
    results = tmp_path / "results" / "walk_run"
    output = results / "generated" / "big_sweep.h5"
    command = [sys.executable, "-m", "tdbn", "generate", "--section", json.dumps(section), "--scenario", "big_sweep",
               "--data", str(results / "data.h5"), "--rbm", str(results / "rbm.h5"),
               "--hidden", str(results / "hidden.h5"), "--crbm", str(results / "crbm.h5"), "--output", str(output)]

    def being_written() -> bool:
        """h5py has begun writing the stage's temporary file."""
        for tmp in output.parent.glob(".big_sweep.h5.*.tmp"):
            with contextlib.suppress(FileNotFoundError):
                if tmp.stat().st_size > 0:
                    return True
        return False

    def caught_in_the_act(stop: signal.Signals) -> subprocess.Popen:
        """Run the stage, freeze it once its temporary file has bytes, and stop it there.

        SIGSTOP first, so that what is on disk cannot move while it is looked at: if the rename
        to the output already happened (a fast machine, a slow poll), the run is thrown away and
        tried again rather than counted, since it proves nothing about a kill mid-write.
        """
        for _attempt in range(5):
            process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 120
            while process.poll() is None and time.monotonic() < deadline:
                if being_written():
                    process.send_signal(signal.SIGSTOP)
                    if not output.exists():
                        process.send_signal(stop)
                        process.send_signal(signal.SIGCONT)
                        process.wait()
                        if not output.exists():
                            return process
                        # Python runs a SIGTERM handler between bytecodes: a rename already under way
                        # in C finishes first. Then the output is whole, and the run proves nothing.
                        assert artifacts.read_artifact(output, "generated")
                        break
                    process.send_signal(signal.SIGCONT)
                    break
                time.sleep(0.0005)
            process.wait()
            output.unlink(missing_ok=True)
            for leftover in output.parent.glob(".big_sweep.h5.*.tmp"):
                leftover.unlink()
        raise AssertionError("in 5 runs the stage never was caught before its output appeared")

    for stop in (signal.SIGKILL, signal.SIGTERM):
        process = caught_in_the_act(stop)
        assert not output.exists()
        leftovers = list(output.parent.glob(".big_sweep.h5.*.tmp"))
        if stop == signal.SIGKILL:
            # nothing can catch SIGKILL: at most the temporary file is left, never a partial output
            assert process.returncode == -signal.SIGKILL
            for leftover in leftovers:
                leftover.unlink()
        else:
            # SIGTERM (scancel's, timeout's) leaves through the cleanup: not even the temporary file.
            # It exits 143, or 1 when the SystemExit lands inside h5py's write, which reports it
            # as its own error (seen once in CI): either way it failed and left nothing
            assert process.returncode in (1, 128 + signal.SIGTERM), process.returncode
            assert not leftovers, leftovers
    # the rule's own output, killed the same way through Snakemake, is remade by the next run
    target = results / "generated" / "walk_to_run.h5"
    snakemake(tmp_path, cmu_root, "results/walk_run/generated/walk_to_run.h5")
    assert artifacts.read_artifact(target, "generated")


@pytest.mark.parametrize(("given", "expected"), [((), "1000 jobs per 10 s"),
                                               (("--max-jobs-per-timespan", "5/1s"), "50 jobs per 10 s"),
                                               (("--max-jobs-per-timespan", "30/1m"), None)])
def test_scheduler_timer_is_spaced_at_the_same_job_rate(cmu_root, tmp_path, given, expected):
    """The Snakefile stretches Snakemake's rate-limit window to 10 s at the rate asked for (its
    timers otherwise multiply, snakemake/snakemake#3744); a window already longer stays."""
    command = [sys.executable, "-m", "snakemake", "results/walk/data.h5", "-s", str(REPO / "Snakefile"),
               "-d", str(tmp_path), "--cores", "1", "--verbose", *given,
               "--configfile", str(REPO / "config.yaml"), str(SMOKE)]
    result = subprocess.run(command, env=snakemake_env(cmu_root), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = [line for line in (result.stderr + result.stdout).splitlines() if "scheduler rate-limit window" in line]
    assert lines == ([] if expected is None else [f"scheduler rate-limit window: {expected}"])
    assert (tmp_path / "results/walk/data.h5").is_file()


def test_diverging_training_names_experiment_and_epoch(cmu_root, tmp_path):
    overlay = tmp_path / "diverge.yaml"
    overlay.write_text("experiments:\n  walk:\n    rbm: {learning_rate: 1.0e+6}\n")
    result = snakemake(tmp_path, cmu_root, "results/walk/rbm.h5", overlays=(overlay,), check=False)
    assert result.returncode != 0
    log = (tmp_path / "results/logs/walk/train_rbm.log").read_text()
    assert "error: experiment walk: rbm.learning_rate = 1000000.0: RBM diverged at epoch" in log
    assert "lower rbm.learning_rate" in log
    assert "Traceback" not in log
    assert not (tmp_path / "results/walk/rbm.h5").exists()
    assert not list((tmp_path / "results/walk").glob(".*tmp"))
