"""The documents under docs/: every number of a rendered table comes from the pipeline's files.

The slow test runs `snakemake docs` on the smoke overlay with two small studies, parses
every table of the rendered documents back, and looks each number up in the CSV row (or
the bench's JSON key) that the table names, formatted as the renderer formats it
(`tdbn.render.docs.format_number`); the config_sha256 of each section read is checked
against the HDF5 artefacts that section made. The same check is fed a tampered number
and a template with a typed table, and must fail on both.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import h5py
import pandas as pd
import pytest
import yaml

from tdbn.render import docs
from tdbn.render.docs import format_number

REPO = Path(__file__).resolve().parents[1]
TEMPLATES = REPO / "docs" / "templates"

# A number as the documents print it: 13, -16.8, 0.968, 1.2e-06
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
CODE = re.compile(r"`[^`]*`")
# A thesis reference (chapter 4 or 5, section N) is the only decimal that prose may hold.
THESIS_SECTION = re.compile(r"^[45]\.\d{1,2}$")


def numbers(text: str) -> list[str]:
    """The numbers of ``text`` outside code spans (names, paths and hashes live in code spans)."""
    return NUMBER.findall(CODE.sub("", text))


def split_row(line: str) -> list[str]:
    cells = re.split(r"(?<!\\)\|", line.strip()[1:-1])
    return [cell.strip().replace("\\|", "|") for cell in cells]


def markdown_tables(text: str) -> list[tuple[dict[str, str] | None, list[str], list[list[str]]]]:
    """Every table of ``text``: (its marker's keys or None, header, body rows)."""
    lines = text.splitlines()
    found, i = [], 0
    while i < len(lines):
        if not lines[i].startswith("|"):
            i += 1
            continue
        start = i
        while i < len(lines) and lines[i].startswith("|"):
            i += 1
        marker = None
        if start and lines[start - 1].startswith("<!-- table:"):
            words = lines[start - 1].removeprefix("<!-- table:").removesuffix("-->").split()
            marker = {"kind": words[0], **dict(word.split("=", 1) for word in words[1:])}
        rows = [split_row(line) for line in lines[start:i]]
        found.append((marker, rows[0], rows[2:]))
    return found


def unquote(cell: str) -> str:
    return cell.strip("`")


class Check:
    """Collects every cell whose numbers are not its source's."""

    def __init__(self, workdir: Path, config: dict):
        self.workdir, self.config, self.problems = workdir, config, []

    def csv(self, relative: str) -> pd.DataFrame:
        table = pd.read_csv(self.workdir / relative, dtype={"target": str})
        table["target"] = table["target"].fillna("") if "target" in table else ""
        return table

    def cell(self, where: str, cell: str, allowed: set[str], required: set[str] = frozenset()) -> None:
        found = numbers(cell)
        for token in found:
            if token not in allowed:
                self.problems.append(f"{where}: {token} in {cell!r} is none of its source's values {sorted(allowed)}")
        for token in {token for token in required if NUMBER.fullmatch(token)} - set(found):
            self.problems.append(f"{where}: {cell!r} lacks its source's {token}")

    def document(self, name: str, text: str) -> None:
        seeds = {str(seed) for spec in (self.config.get("studies") or {}).values() for seed in spec["seeds"]}
        header_numbers = seeds | {str(self.config["seed"])} | {str(len(spec["seeds"])) for spec in
                                                               (self.config.get("studies") or {}).values()}
        for marker, header, rows in markdown_tables(text):
            where = f"{name}, table {header}"
            for cell in header:
                self.cell(where + " header", cell, header_numbers)
            if marker is None:  # a table of names only (a study's variants and their overrides)
                for row in rows:
                    for cell in row:
                        self.cell(where, cell, set())
                continue
            kind = getattr(self, marker["kind"].replace("-", "_"))
            kind(where, marker, rows, header)

    # ------------------------------------------------------------ one per kind
    def claims(self, where, marker, rows, header):
        own = self.csv(f"results/{marker['experiment']}/metrics/summary.csv").set_index("metric")
        study = self.csv(f"results/studies/{marker['study']}/summary.csv")
        study = study[(study["variant"] == "shipped") & (study["experiment"] == marker["experiment"])]
        study = study.set_index("metric")
        for metric, target, value, meeting, spread in rows:
            metric, at = unquote(metric), f"{where}, {unquote(metric)}"
            if target != own.loc[metric, "target"]:
                self.problems.append(f"{at}: target {target!r}, the CSV's {own.loc[metric, 'target']!r}")
            seed_value = format_number(own.loc[metric, "value"])
            self.cell(at, value, {seed_value}, {seed_value})
            met = str(own.loc[metric, "ok"]).lower() == "true"
            if met == ("not met" in value):
                self.problems.append(f"{at}: {value!r} but the CSV's ok is {own.loc[metric, 'ok']}")
            if metric in study.index:
                row = study.loc[metric]
                count = {format_number(round(row.pass_rate * row.n_seeds)), format_number(row.n_seeds)}
                self.cell(at, meeting, count, count)
                self.cell(at, spread, {format_number(row["min"]), format_number(row["max"])},
                          {format_number(row["min"])})
            else:
                self.cell(at, meeting + spread, set())

    def overview(self, where, marker, rows, header):
        study = self.csv(f"results/studies/{marker['study']}/summary.csv")
        for experiment, claims, met, every in rows:
            experiment = unquote(experiment)
            own = self.csv(f"results/{experiment}/metrics/summary.csv")
            # the overview counts the chapter-5 claims; the fidelity group's targets have tables of their own
            own = own[(own["target"] != "") & (own.get("group", "claims") == "claims")]
            self.cell(f"{where}, {experiment}", claims, {str(len(own))}, {str(len(own))})
            count = str(int((own["ok"].astype(str).str.lower() == "true").sum()))
            self.cell(f"{where}, {experiment}", met, {count}, {count})
            mine = study[(study["variant"] == "shipped") & (study["experiment"] == experiment)
                         & study["pass_rate"].notna() & (study.get("group", "claims") == "claims")]
            everywhere = {str(int((mine["pass_rate"] == 1).sum()))} if len(mine) else set()
            self.cell(f"{where}, {experiment}", every, everywhere, everywhere)

    def study_costs(self, where, marker, rows, header):
        summary = self.csv(f"results/studies/{marker['study']}/summary.csv")
        summary = summary[(summary["experiment"] == marker["experiment"]) & summary["pass_rate"].isna()]
        # each column against its own metric's mean and std: the numbers of all the costs together
        # can hold a tampered value by chance (a tiny run's CPU seconds vary)
        metric_of = {label: metric for metric, label in docs.COST_COLUMNS.items()}
        for variant, *cells in rows:
            mine = summary[summary["variant"] == unquote(variant)].set_index("metric")
            for label, cell in zip(header[1:], cells):
                metric = metric_of[label]
                allowed = ({format_number(mine.loc[metric, stat]) for stat in ("mean", "std")}
                           if metric in mine.index else set())
                self.cell(f"{where}, {variant}, {label}", cell, allowed)

    def study_best(self, where, marker, rows, header):
        best = self.csv(f"results/studies/{marker['study']}/best.csv")
        for variant, model, *cells, chosen in rows:
            mine = best[best["variant"] == unquote(variant)]
            allowed = {format_number(v) for column in mine.columns if "share" in column for v in mine[column]}
            for cell in cells:
                self.cell(f"{where}, {variant}", cell, allowed)
            if (chosen == "yes") != bool(len(mine) and str(mine["best"].iloc[0]).lower() == "true"):
                self.problems.append(f"{where}, {variant}: best {chosen!r}, the CSV's {list(mine['best'])}")

    def study_claims(self, where, marker, rows, header):
        summary = self.csv(f"results/studies/{marker['study']}/summary.csv")
        claims = self.csv(f"results/studies/{marker['study']}/claims.csv")
        summary = summary[(summary["experiment"] == marker["experiment"]) & summary["pass_rate"].notna()]
        variants = [unquote(cell) for cell in header[2:]]
        for metric, target, *cells in rows:
            metric = unquote(metric)
            targets = set(claims.loc[(claims["metric"] == metric) & (claims["experiment"] == marker["experiment"]),
                                     "target"])
            if targets != {target}:
                self.problems.append(f"{where}, {metric}: target {target!r}, the CSV's {targets}")
            for variant, cell in zip(variants, cells):
                mine = summary[(summary["metric"] == metric) & (summary["variant"] == variant)]
                allowed = set()
                for row in mine.itertuples():
                    allowed |= {format_number(round(row.pass_rate * row.n_seeds)), format_number(row.n_seeds),
                                format_number(row.mean)}
                self.cell(f"{where}, {metric}, {variant}", cell, allowed, allowed)

    def study_fill(self, where, marker, rows, header):
        fill = pd.read_csv(self.workdir / f"results/studies/{marker['study']}/fill.csv")
        fill = fill[fill["experiment"] == marker["experiment"]]
        for variant, part, method, rms, cumulative, below in rows:
            variant, part, method = unquote(variant), unquote(part), unquote(method)
            mine = fill[(fill["variant"] == variant) & (fill["part"] == part)]
            group = mine[mine["method"] == method].set_index("seed")
            at = f"{where}, {variant} {part} {method}"
            for cell, column in ((rms, "rms_degrees"), (cumulative, "cumulative_error")):
                allowed = {format_number(group[column].agg(stat)) for stat in ("mean", "min", "max")}
                self.cell(at, cell, allowed, allowed)
            nearest = mine[mine["method"] == docs.NEAREST].set_index("seed")
            if method == docs.NEAREST:
                self.cell(at, below, set())
                continue
            count = int(((group["rms_degrees"] < nearest["rms_degrees"])
                         & (group["cumulative_error"] < nearest["cumulative_error"])).sum())
            expected = {format_number(count), format_number(len(group))}
            self.cell(at, below, expected, expected)

    def sections(self, where, marker, rows, header):
        for cell, metrics, sha in rows:
            owner = Path(self.workdir, unquote(metrics)).parent
            made = {h5py.File(path, "r").attrs["config_sha256"] for path in (owner / "generated").glob("*.h5")}
            if made != {unquote(sha)}:
                self.problems.append(f"{where}, {cell}: config_sha256 {sha}, its artefacts carry {made or 'none'}")

    def bench_where(self, where, marker, rows, header):
        self._bench(where, rows, {label: key for key, label in docs.BENCH_PROVENANCE.items()})

    def bench(self, where, marker, rows, header):
        self._bench(where, rows, None)

    def _bench(self, where, rows, keys):
        result = json.loads((self.workdir / docs.BENCH_JSON).read_text())
        for name, value in rows:
            key = keys[name] if keys is not None else unquote(name)
            if key not in result:
                self.problems.append(f"{where}: {name} is no key of the bench's JSON")
                continue
            expected = format_number(result[key]) if isinstance(result[key], (int, float)) else str(result[key])
            if value != expected:
                self.problems.append(f"{where}, {name}: {value!r}, the JSON's {expected!r}")


def check_documents(workdir: Path, config: dict, texts: dict[str, str]) -> list[str]:
    check = Check(workdir, config)
    for name, text in texts.items():
        check.document(name, text)
    return check.problems


# ------------------------------------------------------------------ fast tests
@pytest.mark.parametrize("value, text", [(13.0, "13"), (0.96812, "0.968"), (62012.7, "62013"),
                                         (1.2e-6, "1.2e-06"), (float("nan"), "–"), (None, "–"), (-16.83, "-16.8")])
def test_numbers_are_formatted_one_way(value, text):
    assert format_number(value) == text


def prose_problems(name: str, text: str) -> list[str]:
    """A template (or hand-written page) holds no table and no decimal but a thesis section."""
    problems = []
    in_code = False
    for number, line in enumerate(text.splitlines(), 1):
        if line.startswith("```"):
            in_code = not in_code
        if in_code or line.startswith("<!--"):
            continue
        if line.startswith("|") and name.startswith("templates/"):
            problems.append(f"{name}, line {number}: a typed table (tables come from placeholders)")
        for token in numbers(re.sub(r"\{\{.*?\}\}", "", line)):
            if "." in token and not THESIS_SECTION.match(token):
                problems.append(f"{name}, line {number}: typed number {token}")
    return problems


def test_templates_and_pages_type_no_measured_number():
    pages = {f"templates/{path.name}": path.read_text() for path in sorted(TEMPLATES.glob("*.md"))}
    assert {"templates/results.md", "templates/studies.md", "templates/bench.md"} <= set(pages)
    for name in ("README.md", "docs/usage.md", "docs/cluster.md"):
        pages[name] = (REPO / name).read_text()
    assert [problem for name, text in pages.items() for problem in prose_problems(name, text)] == []
    # the check sees a typed table and a typed figure
    assert len(prose_problems("templates/x.md", "| a | 0.968 |\nthe walk period is 0.97 of training\n")) == 3


def test_a_bad_placeholder_names_the_template_and_line():
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    with pytest.raises(docs.DocsError, match=r"t\.md, line 3: unknown placeholder 'tabel'"):
        docs.template_inputs("# x\n\n{{ tabel walk }}\n", config, template="t.md")
    with pytest.raises(docs.DocsError, match=r"t\.md, line 1: experiments\.jog: no such experiment"):
        docs.template_inputs("{{ claims jog robustness }}\n", config, template="t.md")
    with pytest.raises(docs.DocsError, match=r"t\.md, line 1: studies\.nope: no such study"):
        docs.template_inputs("{{ overview nope }}\n", config, template="t.md")


def test_a_study_not_built_fails_or_says_so(tmp_path):
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    with pytest.raises(docs.DocsError, match=r"t\.md, line 1: results/studies/robustness/summary\.csv: not found"):
        docs.render("{{ studies }}\n", config, root=tmp_path, commit="abc", template="t.md")
    text = docs.render("{{ studies }}\n", config, root=tmp_path, commit="abc", missing_studies=True)
    for study in config["studies"]:
        assert f"## `{study}`\n\nNot run on this checkout: `snakemake study_{study}` builds it" in text


def test_the_bench_table_says_it_has_not_been_run(tmp_path):
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    text = docs.render("{{ bench }}\n", config, root=tmp_path, commit="abc")
    assert "has not been run" in text and "python -m tdbn bench --json --output results/bench.json" in text
    assert markdown_tables(text) == []
    assert docs.template_inputs("{{ bench }}\n", config, root=tmp_path) == []


@pytest.mark.slow
def test_the_bench_saves_where_and_when_and_its_table_shows_them(tmp_path, cmu_root):
    """A real bench run (one repeat, no DAG) with --output; its table is the JSON's figures."""
    from tdbn.cli import bench
    from tdbn.experiments.config import load_config

    config = load_config(REPO / "config.yaml")
    walk = bench.load_walk(config, data_h5=None, cmu_root=cmu_root)
    output = tmp_path / docs.BENCH_JSON
    bench.main(json_output=True, walk=walk, repeats=1, stream=open(tmp_path / "log", "w"), output=output,
               precision="float32", training_precision="float32")
    saved = json.loads(output.read_text())
    for key in docs.BENCH_PROVENANCE:
        assert key in saved, key
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", saved["measured_utc"])
    assert saved["commit"].split()[0] == subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"],
                                                        capture_output=True, text=True).stdout.strip()
    assert docs.template_inputs("{{ bench }}\n", config, root=tmp_path) == [docs.BENCH_JSON]
    text = docs.render("{{ bench }}\n", config, root=tmp_path, commit="abc")
    (where, _, rows), (figures, _, bench_rows) = [(m, h, r) for m, h, r in markdown_tables(text)]
    assert where["kind"] == "bench-where" and figures["kind"] == "bench"
    assert len(bench_rows) == sum(isinstance(v, (int, float)) for k, v in saved.items()
                                  if k not in docs.BENCH_PROVENANCE)
    assert check_documents(tmp_path, config, {"bench.md": text}) == []
    tampered = text.replace(f"| `train_walk_s` | {format_number(saved['train_walk_s'])} |", "| `train_walk_s` | 0.5 |")
    assert tampered != text and len(check_documents(tmp_path, config, {"bench.md": tampered})) == 1


# ------------------------------------------------------------------ the rule
@pytest.fixture(scope="module")
def docs_run(tmp_path_factory, cmu_root):
    """`snakemake docs` over the smoke config with two small studies of the walk."""
    from test_pipeline import smoke_config, snakemake_env

    workdir = tmp_path_factory.mktemp("docs")
    config = smoke_config()
    config["studies"] = {"robustness": {"experiments": ["walk"], "seeds": [0, 1]},
                         "ablations": {"experiments": ["walk"], "variants": {"order2": {"crbm.order": 2}},
                                       "seeds": [0, 1]}}
    configfile = workdir / "config.yaml"
    configfile.write_text(yaml.safe_dump(config, sort_keys=False))
    command = ["timeout", "-s", "INT", "3000", sys.executable, "-m", "snakemake", "docs", "-s", str(REPO / "Snakefile"),
               "-d", str(workdir), "--cores", "2", "--quiet", "all", "--configfile", str(configfile)]
    # about 150 short jobs: a few minutes on an idle 2-core machine, far longer on a loaded one
    result = subprocess.run(command, env=snakemake_env(cmu_root), capture_output=True, text=True, timeout=3100)
    assert result.returncode == 0, result.stderr[-5000:]
    return workdir, config


@pytest.mark.slow
def test_every_number_of_the_rendered_docs_comes_from_a_csv(docs_run):
    workdir, config = docs_run
    texts = {path.name: path.read_text() for path in sorted((workdir / "docs").glob("*.md"))}
    assert set(texts) == {path.name for path in TEMPLATES.glob("*.md")}
    kinds = [marker["kind"] for text in texts.values() for marker, _, _ in markdown_tables(text) if marker]
    for kind in ("overview", "claims", "study-costs", "study-claims", "sections"):
        assert kind in kinds, kind
    checked = sum(len(numbers(cell)) for text in texts.values() for marker, _, rows in markdown_tables(text)
                  if marker and marker["kind"] != "sections" for row in rows for cell in row)
    assert checked > 100  # the tables hold numbers, and the check reads them
    assert check_documents(workdir, config, texts) == []
    # every experiment of the config and every study is rendered, each table names the commit
    for experiment in config["experiments"]:
        assert f"<!-- table: claims experiment={experiment} " in texts["results.md"], experiment
    for study in config["studies"]:
        assert f"## `{study}`" in texts["studies.md"]
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert f"commit `{head}" in texts["results.md"] and "has not been run" in texts["bench.md"]


@pytest.mark.slow
def test_the_check_fails_on_a_tampered_number_or_a_typed_table(docs_run):
    workdir, config = docs_run
    text = (workdir / "docs" / "results.md").read_text()
    own = pd.read_csv(workdir / "results/walk/metrics/summary.csv", dtype={"target": str})
    row = own[own["target"].notna() & own["value"].notna()].iloc[0]  # a number to tamper with (not "–")
    line = next(line for line in text.splitlines() if line.startswith(f"| `{row.metric}` |"))
    cells = split_row(line)
    cells[2] = cells[2].replace(format_number(row.value), format_number(row.value * 1.5 + 1))
    tampered = text.replace(line, "| " + " | ".join(cells) + " |")
    assert tampered != text
    assert any(row.metric in problem for problem in check_documents(workdir, config, {"results.md": tampered}))
    # a template with a table typed into its prose renders a table no source backs
    template = (TEMPLATES / "results.md").read_text() + "\n| claim | seed 0 |\n| --- | --- |\n| walk period | 0.97 |\n"
    rendered = docs.render(template, config, root=workdir, commit="abc")
    problems = check_documents(workdir, config, {"results.md": rendered})
    assert len(problems) == 1 and "0.97" in problems[0]
    # a number changed in any kind of table is caught
    texts = {path.name: path.read_text() for path in (workdir / "docs").glob("*.md")}
    for name, text in texts.items():
        lines = text.splitlines()
        for at, line in enumerate(lines):
            if line.startswith("<!-- table: ") and "sections" not in line:
                body = at + 3  # marker, header, rule, first row
                cells = split_row(lines[body])
                column = next(i for i, cell in enumerate(cells) if numbers(cell))
                token = numbers(cells[column])[0]
                cells[column] = cells[column].replace(token, format_number(float(token) * 1.5 + 1), 1)
                tampered = "\n".join([*lines[:body], "| " + " | ".join(cells) + " |", *lines[body + 1:]])
                assert check_documents(workdir, config, {name: tampered}), (name, line)
    # an artefact made by another config does not match the section's config_sha256
    sections = next(rows for marker, _, rows in markdown_tables(text) if marker and marker["kind"] == "sections")
    fake = text.replace(sections[0][2], "`" + "0" * 64 + "`")
    assert any("config_sha256" in problem for problem in check_documents(workdir, config, {"results.md": fake}))
