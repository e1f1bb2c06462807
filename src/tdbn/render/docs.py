"""Markdown documents rendered from the pipeline's tables (``snakemake docs``).

A template (``docs/templates/<doc>.md``) is prose with placeholders. Every number of a
rendered document comes from a file the pipeline or the bench wrote: an experiment's
``metrics/summary.csv``, a study's ``summary.csv``, or the bench's JSON
(``python -m tdbn bench --json --output results/bench.json``). Nothing measured is typed
into a template. A placeholder stands alone on its line:

=====================================  =================================================
``{{ overview STUDY }}``               per experiment of the config: its claims (rows
                                       with a target), those met at the config's seed,
                                       and those met on every seed of ``STUDY``
``{{ claims EXPERIMENT STUDY }}``      the experiment's claims: target, the value at the
                                       config's seed, seeds of ``STUDY`` meeting it, range
``{{ studies }}``                      every study of the config: its variants, then per
                                       experiment its costs and each claim's pass count
``{{ bench }}``                        the bench's figures, where and when measured, or
                                       that it has not been run
=====================================  =================================================

Inline, ``{{ commit }}`` is the checkout's commit (:func:`checkout_commit`). Each table is
preceded by a marker comment ``<!-- table: <kind> key=value ... -->`` naming what it
shows, and followed by its sources: the files, the commit, and the ``config_sha256`` of
every experiment section whose metrics it reads (the SHA-256 that the section's
artefacts carry as their root attribute). A summary's rows may carry a ``group``
column; the rows of each group other than the chapter-5 claims get a table of their own.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tdbn.hashing import config_sha256
from tdbn.experiments.cells import artefact_owners, artefact_path
from tdbn.experiments.studies import SHIPPED, all_sections
from tdbn.measures.study_tables import BEST_TABLE, SELECTION_EXPERIMENTS

__all__ = ["DocsError", "checkout_commit", "format_number", "render", "template_inputs", "BENCH_JSON"]

BENCH_JSON = "results/bench.json"
CLAIMS_GROUP = "claims"  # a summary row without a group: a chapter-5 claim
NOT_AVAILABLE = "–"
# The fill-in baseline a study's fill-in table compares every other method with (a method of
# tdbn.experiments.fill.METHODS; the target: the model below it on both errors)
NEAREST = "nearest"

_DIRECTIVE = re.compile(r"^\{\{\s*(\w+)((?:\s+[\w.-]+)*)\s*\}\}\s*$")
_INLINE = re.compile(r"\{\{\s*(\w+)\s*\}\}")


class DocsError(ValueError):
    """A template or an input the renderer cannot use; the message names the file and what to change."""


def format_number(value: Any) -> str:
    """How every number appears in the documents: integers whole, others to 3 significant
    digits (whole above 1000), a missing value as a dash."""
    if value is None or isinstance(value, str) and value.strip() == "":
        return NOT_AVAILABLE
    if isinstance(value, bool):
        return "yes" if value else "no"
    value = float(value)
    if not math.isfinite(value):
        return NOT_AVAILABLE
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    if abs(value) >= 1000:
        return f"{value:.0f}"
    return f"{value:.3g}"


def checkout_commit(root: str | Path = ".") -> str:
    """HEAD of the git checkout at ``root``, with ``uncommitted changes`` when its files differ
    from it (the rendered ``docs/*.md`` aside), or ``not a git checkout``."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout

    try:
        head = git("rev-parse", "HEAD").strip()
        dirty = git("status", "--porcelain", "--", ".", ":(exclude)docs/*.md").strip()
    except (OSError, subprocess.CalledProcessError):
        return "not a git checkout"
    return f"{head} with uncommitted changes" if dirty else head


# ----------------------------------------------------------------- the sources
@dataclass
class _Sources:
    """The config's sections and where their metrics are; reads each CSV once."""

    config: dict[str, Any]
    root: Path
    sections: dict[str, dict[str, Any]] | None = None  # tdbn.experiments.studies.all_sections
    owners: dict[str, dict[str, str]] | None = None  # tdbn.experiments.studies.artefact_owners
    _tables: dict[Path, Any] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        if self.sections is None:
            self.sections = all_sections(self.config)
        if self.owners is None:
            self.owners = artefact_owners(self.sections)

    def metrics_dir(self, cell: str) -> str:
        """``results/<owner>/metrics``: the folder the cell's metrics are built in."""
        return artefact_path(self.owners, cell, "metrics")

    def section_sha(self, cell: str) -> str:
        """config_sha256 of the section that made the cell's metrics: the root attribute of the
        generated artefacts beside them (which may predate the config), else the owner's section's."""
        import h5py

        made = sorted((self.root / self.metrics_dir(cell)).parent.glob("generated/*.h5"))
        if made:
            with h5py.File(made[0], "r") as handle:
                return str(handle.attrs["config_sha256"])
        return config_sha256(self.sections[self.owners[cell]["metrics"]])

    def csv(self, relative: str):
        import pandas as pd

        path = self.root / relative
        if path not in self._tables:
            if not path.is_file():
                raise DocsError(f"{relative}: not found; run `snakemake docs`, which builds it")
            table = pd.read_csv(path, dtype={"target": str})
            if "target" in table:
                table["target"] = table["target"].fillna("")
            if "group" in table:
                table["group"] = table["group"].fillna("").replace("", CLAIMS_GROUP)
            self._tables[path] = table
        return self._tables[path]

    def summary(self, cell: str):
        return self.csv(f"{self.metrics_dir(cell)}/summary.csv")

    def study(self, study: str) -> dict[str, Any]:
        studies = self.config.get("studies") or {}
        if study not in studies:
            raise DocsError(f"studies.{study}: no such study in the config (known: {', '.join(studies) or 'none'})")
        return studies[study]

    def study_cells(self, study: str, experiment: str | None = None) -> list[str]:
        return [cell for cell, section in self.sections.items()
                if cell.startswith(f"studies/{study}/")
                and (experiment is None or section["experiment"] == experiment)]


def _groups(table) -> list[str]:
    return list(dict.fromkeys(table["group"])) if "group" in table else [CLAIMS_GROUP]


def _in_group(table, group: str):
    return table[table["group"] == group] if "group" in table else table


def _markdown_table(header: list[str], rows: list[list[str]]) -> list[str]:
    def line(cells):
        return "| " + " | ".join(str(cell).replace("|", "\\|") for cell in cells) + " |"

    return [line(header), line(["---"] * len(header)), *(line(row) for row in rows)]


def _marker(kind: str, **keys: str) -> str:
    return "<!-- table: " + " ".join([kind, *(f"{key}={value}" for key, value in keys.items())]) + " -->"


@dataclass
class _Renderer:
    sources: _Sources
    commit: str
    missing_studies: bool = False  # a study not built says so, instead of failing (never in the rule)

    # ------------------------------------------------------------- provenance
    def provenance(self, files: list[str], cells: list[str]) -> list[str]:
        lines = ["", "<sub>From " + ", ".join(f"`{f}`" for f in dict.fromkeys(files))
                 + f"; commit `{self.commit}`.</sub>"]
        if cells:
            rows = [[f"`{cell}`", f"`{self.sources.metrics_dir(cell)}`", f"`{self.sources.section_sha(cell)}`"]
                    for cell in dict.fromkeys(cells)]
            lines += ["", f"<details><summary>config_sha256 of the experiment sections read</summary>", "",
                      _marker("sections"), *_markdown_table(["section", "metrics", "config_sha256"], rows),
                      "", "</details>"]
        return lines

    # ------------------------------------------------------------- directives
    def seed(self) -> int:
        return int(self.sources.config["seed"])

    def study_summary(self, study: str):
        self.sources.study(study)
        return self.sources.csv(f"results/studies/{study}/summary.csv")

    def overview(self, study: str) -> list[str]:
        summary = self.study_summary(study)
        seeds = self.sources.study(study)["seeds"]
        experiments = list(self.sources.config["experiments"])
        rows, cells = [], []
        for experiment in experiments:
            own = self.sources.summary(experiment)
            claims = _in_group(own[own["target"] != ""], CLAIMS_GROUP)
            met = int((claims["ok"].astype(str).str.lower() == "true").sum())
            studied = self.sources.study_cells(study, experiment)
            cells += [experiment, *studied]
            if studied:
                mine = summary[(summary["variant"] == SHIPPED) & (summary["experiment"] == experiment)
                               & summary["pass_rate"].notna()]
                mine = _in_group(mine, CLAIMS_GROUP)
                every = format_number(int((mine["pass_rate"] == 1).sum()))
            else:
                every = NOT_AVAILABLE
            rows.append([f"`{experiment}`", format_number(len(claims)), format_number(met), every])
        header = ["experiment", "claims", f"met on seed {self.seed()}",
                  f"met on every seed of `{study}` ({len(seeds)} seeds)"]
        files = [f"{self.sources.metrics_dir(e)}/summary.csv" for e in experiments]
        return [_marker("overview", study=study), *_markdown_table(header, rows),
                *self.provenance([*files, f"results/studies/{study}/summary.csv"], cells)]

    def claims(self, experiment: str, study: str) -> list[str]:
        if experiment not in self.sources.config["experiments"]:
            raise DocsError(f"experiments.{experiment}: no such experiment in the config")
        own = self.sources.summary(experiment)
        studied = self.sources.study_cells(study, experiment)
        summary = self.study_summary(study)
        shipped = summary[(summary["variant"] == SHIPPED) & (summary["experiment"] == experiment)]
        lines: list[str] = []
        for group in _groups(own):
            rows = []
            for row in _in_group(own[own["target"] != ""], group).itertuples():
                value = format_number(row.value)
                if str(row.ok).lower() != "true":
                    value += " (not met)"
                over = shipped[shipped["metric"] == row.metric]
                if studied and len(over):
                    seeds = over.iloc[0]
                    meeting = f"{format_number(round(seeds.pass_rate * seeds.n_seeds))} of {format_number(seeds.n_seeds)}"
                    low, high = format_number(seeds["min"]), format_number(seeds["max"])
                    spread = low if low == high else f"{low} to {high}"
                else:
                    meeting = spread = NOT_AVAILABLE
                rows.append([f"`{row.metric}`", row.target, value, meeting, spread])
            if not rows:
                continue
            if group != CLAIMS_GROUP:
                lines += [f"Group `{group}`:", ""]
            header = ["metric", "target", f"seed {self.seed()}", f"seeds of `{study}` meeting it", "range over the seeds"]
            lines += [_marker("claims", experiment=experiment, study=study, group=group),
                      *_markdown_table(header, rows), ""]
        if not lines:
            return [f"`{experiment}` has no metric with a target."]
        files = [f"{self.sources.metrics_dir(experiment)}/summary.csv"]
        if studied:
            files.append(f"results/studies/{study}/summary.csv")
        return [*lines[:-1], *self.provenance(files, [experiment, *studied])]

    def studies(self) -> list[str]:
        lines: list[str] = []
        for study, spec in (self.sources.config.get("studies") or {}).items():
            lines += self.study(study, spec) + [""]
        return lines[:-1] if lines else ["The config names no study."]

    def study(self, study: str, spec: dict[str, Any]) -> list[str]:
        if self.missing_studies and not (self.sources.root / f"results/studies/{study}/summary.csv").is_file():
            return [f"## `{study}`", "", f"Not run on this checkout: `snakemake study_{study}` builds it, and "
                    f"`snakemake docs` renders its tables here."]
        summary = self.study_summary(study)
        variants = {SHIPPED: {}, **{k: v for k, v in (spec.get("variants") or {}).items() if k != SHIPPED}}
        seeds = ", ".join(str(seed) for seed in spec["seeds"])
        lines = [f"## `{study}`", "",
                 f"`snakemake study_{study}`: experiments {', '.join(f'`{e}`' for e in spec['experiments'])}; "
                 f"seeds {seeds}. Variants (dotted keys of the experiment's config; `shipped` has none):", "",
                 *_markdown_table(["variant", "overrides"],
                                  [[f"`{name}`", f"`{json.dumps(overrides or {}, sort_keys=True)}`"]
                                   for name, overrides in variants.items()]), ""]
        lines += self.best(study)
        for experiment in spec["experiments"]:
            rows = summary[summary["experiment"] == experiment]
            present = [v for v in variants if (rows["variant"] == v).any()]
            if not present:
                continue
            lines += [f"### `{study}`: `{experiment}`", ""]
            costs = rows[rows["pass_rate"].isna()]
            cost_rows = []
            for variant in present:
                mine = costs[costs["variant"] == variant].set_index("metric")
                cost_rows.append([f"`{variant}`", *(self._mean_std(mine, metric) for metric in COST_COLUMNS)])
            lines += [_marker("study-costs", study=study, experiment=experiment),
                      *_markdown_table(["variant", *COST_COLUMNS.values()], cost_rows), ""]
            claims = rows[rows["pass_rate"].notna()]
            targets = self._targets(study, experiment)
            for group in _groups(claims):
                mine = _in_group(claims, group)
                metrics = list(dict.fromkeys(mine["metric"]))
                table = []
                for metric in metrics:
                    cells = [f"`{metric}`", targets.get(metric, "")]
                    for variant in present:
                        hit = mine[(mine["metric"] == metric) & (mine["variant"] == variant)]
                        if len(hit):
                            r = hit.iloc[0]
                            cells.append(f"{format_number(round(r.pass_rate * r.n_seeds))}/{format_number(r.n_seeds)}"
                                         f" ({format_number(r['mean'])})")
                        else:
                            cells.append(NOT_AVAILABLE)
                    table.append(cells)
                if group != CLAIMS_GROUP:
                    lines += [f"Group `{group}`:", ""]
                lines += [_marker("study-claims", study=study, experiment=experiment, group=group),
                          *_markdown_table(["metric", "target", *(f"`{v}`" for v in present)], table), ""]
            fill = self.fill(study, experiment, present)
            lines += fill
            files = [f"results/studies/{study}/summary.csv", f"results/studies/{study}/claims.csv"]
            lines += [*self.provenance(files + ([f"results/studies/{study}/fill.csv"] if fill else []),
                                       self.sources.study_cells(study, experiment))[1:], ""]
        return lines[:-1]

    def best(self, study: str) -> list[str]:
        """The study's ``best.csv``, where its tables have one: each variant's model, its share of
        the claims met per experiment and over the selection's experiments, and each model's best."""
        relative = f"results/studies/{study}/{BEST_TABLE}"
        if not (self.sources.root / relative).is_file():
            return []
        table = self.sources.csv(relative)
        shares = [column for column in table.columns if column.startswith("claims_share_")]
        header = ["variant", "model", *(f"share of claims met, `{c.removeprefix('claims_share_')}`" for c in shares),
                  f"mean over {', '.join(f'`{e}`' for e in SELECTION_EXPERIMENTS)}", "best of its model"]
        rows = [[f"`{row['variant']}`", f"`{row['model']}`", *(format_number(row[c]) for c in shares),
                 format_number(row["selection_share"]), "yes" if str(row["best"]).lower() == "true" else ""]
                for _, row in table.iterrows()]
        return [f"Each variant's share of the claims met (the mean over the seeds) and its mean over "
                f"{' and '.join(f'`{e}`' for e in SELECTION_EXPERIMENTS)}, which picks each model's best: "
                f"the selection and this report use the same seeds.", "",
                _marker("study-best", study=study), *_markdown_table(header, rows),
                *self.provenance([relative], [])[1:], ""]
    def fill(self, study: str, experiment: str, variants: list[str]) -> list[str]:
        """The experiment's fill-in over the study's seeds (``fill.csv``), per variant, part and
        method: the mean RMS degrees and cumulative error, their range, and how many seeds put the
        method below ``nearest`` on both; nothing where the experiment does not fill in."""
        table = self.sources.csv(f"results/studies/{study}/fill.csv")
        table = table[table["experiment"] == experiment]
        if table.empty:
            return []
        rows = []
        for variant in [v for v in variants if (table["variant"] == v).any()]:
            mine = table[table["variant"] == variant]
            for (part, method), group in mine.groupby(["part", "method"], sort=False):
                nearest = mine[(mine["part"] == part) & (mine["method"] == NEAREST)].set_index("seed")
                cells = [f"`{variant}`", f"`{part}`", f"`{method}`"]
                for column in ("rms_degrees", "cumulative_error"):
                    low, high = format_number(group[column].min()), format_number(group[column].max())
                    spread = low if low == high else f"{low} to {high}"
                    cells.append(f"{format_number(group[column].mean())} ({spread})")
                if method == NEAREST or nearest.empty:
                    cells.append("")
                else:
                    mine_by_seed = group.set_index("seed")
                    below = ((mine_by_seed["rms_degrees"] < nearest["rms_degrees"])
                             & (mine_by_seed["cumulative_error"] < nearest["cumulative_error"]))
                    cells.append(f"{format_number(int(below.sum()))}/{format_number(group['seed'].nunique())}")
                rows.append(cells)
        header = ["variant", "part", "method", "RMS degrees: mean (range)", "cumulative error: mean (range)",
                  f"seeds below `{NEAREST}` on both"]
        return ["Fill-in (`fill.csv`):", "", _marker("study-fill", study=study, experiment=experiment),
                *_markdown_table(header, rows), ""]

    def _targets(self, study: str, experiment: str) -> dict[str, str]:
        claims = self.sources.csv(f"results/studies/{study}/claims.csv")
        mine = claims[(claims["experiment"] == experiment) & (claims["target"] != "")]
        return dict(zip(mine["metric"], mine["target"]))

    @staticmethod
    def _mean_std(rows, metric: str) -> str:
        if metric not in rows.index:
            return NOT_AVAILABLE
        row = rows.loc[metric]
        mean, std = format_number(row["mean"]), format_number(row["std"])
        return mean if std == NOT_AVAILABLE else f"{mean} ± {std}"

    def bench(self) -> list[str]:
        path = self.sources.root / BENCH_JSON
        command = f"`python -m tdbn bench --json --output {BENCH_JSON}`"
        if not path.is_file():
            return [f"The bench has not been run on this checkout: {command} measures it, and "
                    f"`snakemake docs` then renders its figures here."]
        try:
            result = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise DocsError(f"{BENCH_JSON}: not JSON ({exc}); run {command} again") from None
        if not isinstance(result, dict):
            raise DocsError(f"{BENCH_JSON}: not one JSON object; run {command} again")
        where = [[label, format_number(result[key]) if isinstance(result.get(key), (int, float))
                  else str(result.get(key, NOT_AVAILABLE))] for key, label in BENCH_PROVENANCE.items()]
        figures = [[f"`{key}`", format_number(value)] for key, value in sorted(result.items())
                   if key not in BENCH_PROVENANCE and isinstance(value, (int, float))]
        return [_marker("bench-where"), *_markdown_table(["measured", ""], where), "",
                _marker("bench"), *_markdown_table(["figure", "value"], figures),
                "", f"<sub>From `{BENCH_JSON}`, written by {command}; rendered at commit `{self.commit}`.</sub>"]


# The summary rows of a study's costs (tdbn.experiments.studies.COST_METRICS) shown per variant
COST_COLUMNS = {"claims_pass_rate": "share of claims met", "parameters": "parameters",
                "training_cpu_s": "training CPU s",
                "generation_frames_per_cpu_s": "generated frames per CPU s"}

# The bench JSON's keys that say where and when it was measured (tdbn.cli.bench.provenance)
BENCH_PROVENANCE = {"measured_utc": "when (UTC)", "host": "host", "cpu": "CPU", "cpu_count": "CPUs",
                    "blas": "BLAS", "commit": "commit", "package_version": "package version",
                    "load_average_1min_at_start": "load average at the start (1 min)"}


# --------------------------------------------------------------------- entry
def _directives(text: str, template: str) -> list[tuple[int, str, list[str]]]:
    """(line number, name, arguments) of every placeholder line; unknown names fail."""
    found = []
    for number, line in enumerate(text.splitlines(), 1):
        match = _DIRECTIVE.match(line.strip())
        if not match:
            if "{{" in line and not all(m.group(1) in _INLINE_NAMES for m in _INLINE.finditer(line)):
                raise DocsError(f"{template}, line {number}: unknown placeholder in {line.strip()!r} "
                                f"(inline: {', '.join(_INLINE_NAMES)})")
            continue
        name, args = match.group(1), match.group(2).split()
        if name in _INLINE_NAMES:
            continue
        if name not in _ARITY:
            raise DocsError(f"{template}, line {number}: unknown placeholder {name!r} "
                            f"(known: {', '.join(sorted(_ARITY))})")
        if len(args) != _ARITY[name]:
            raise DocsError(f"{template}, line {number}: {name} takes {_ARITY[name]} argument(s), "
                            f"got {len(args)}: {line.strip()!r}")
        found.append((number, name, args))
    return found


_ARITY = {"overview": 1, "claims": 2, "studies": 0, "bench": 0}
_INLINE_NAMES = ("commit",)


def template_inputs(text: str, config: dict[str, Any], template: str = "template", root: str | Path = ".",
                    sections: dict | None = None, owners: dict | None = None) -> list[str]:
    """The files (metrics folders, study tables, the bench JSON if present) that a template's
    placeholders read: the inputs of its rule. ``sections`` and ``owners``, if the caller has
    them, are the config's (:func:`tdbn.experiments.studies.all_sections`, ``artefact_owners``)."""
    sources = _Sources(config, Path(root), sections, owners)
    inputs: list[str] = []
    for number, name, args in _directives(text, template):
        try:
            if name == "overview":
                sources.study(args[0])
                inputs += [sources.metrics_dir(e) for e in config["experiments"]]
                inputs.append(f"results/studies/{args[0]}/summary.csv")
            elif name == "claims":
                if args[0] not in config["experiments"]:
                    raise DocsError(f"experiments.{args[0]}: no such experiment in the config")
                sources.study(args[1])
                inputs += [sources.metrics_dir(args[0]), f"results/studies/{args[1]}/summary.csv"]
            elif name == "studies":
                for study in config.get("studies") or {}:
                    inputs += [f"results/studies/{study}/{table}"
                               for table in ("summary.csv", "claims.csv", "fill.csv", BEST_TABLE)]
            elif name == "bench" and (Path(root) / BENCH_JSON).is_file():
                inputs.append(BENCH_JSON)
        except DocsError as exc:
            raise DocsError(f"{template}, line {number}: {exc}") from None
    return list(dict.fromkeys(inputs))


def render(text: str, config: dict[str, Any], root: str | Path = ".", commit: str | None = None,
           template: str = "template", missing_studies: bool = False) -> str:
    """The template ``text`` with every placeholder replaced, reading under ``root``.

    With ``missing_studies``, a study whose tables are not built is rendered as not run
    (``snakemake docs`` builds every study first, so its documents never need it)."""
    renderer = _Renderer(_Sources(config, Path(root)), commit or checkout_commit(root), missing_studies)
    directives = {number: (name, args) for number, name, args in _directives(text, template)}
    out: list[str] = []
    for number, line in enumerate(text.splitlines(), 1):
        if number in directives:
            name, args = directives[number]
            try:
                out += getattr(renderer, name)(*args)
            except DocsError as exc:
                raise DocsError(f"{template}, line {number}: {exc}") from None
        else:
            out.append(_INLINE.sub(lambda m: f"`{renderer.commit}`", line))
    return "\n".join(out) + "\n"


def write(template: str | Path, config: dict[str, Any], output: str | Path, root: str | Path = ".",
          checkout: str | Path = ".", missing_studies: bool = False) -> Path:
    """Render ``template`` into ``output``, whole or not at all (``missing_studies``: see :func:`render`)."""
    from tdbn.files import atomic_write_bytes

    text = Path(template).read_text(encoding="utf-8")
    rendered = render(text, config, root, checkout_commit(checkout), template=str(template),
                      missing_studies=missing_studies)
    banner = (f"<!-- Written by `python -m tdbn docs` (which `snakemake docs` runs) from docs/templates/"
              f"{Path(template).name}: edit the template, not this file. -->\n")
    return atomic_write_bytes(output, (banner + rendered).encode("utf-8"))
