"""The scoreboard's tables, as aligned text for the terminal and as Markdown for docs/results.md.

Every table is a `Table` (title, header, rows of strings) built from the run summaries;
`text` and `markdown` only format it.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from bench.scoreboard.metrics import FrameError, RunSummary, summarise
from bench.scoreboard.thesis import TIME_S, occluded_scenario, thesis_amse

#: the bounds the default tracker must meet on every bounded scenario (mm)
MEAN_BOUND_MM, MAX_BOUND_MM = 3.0, 10.0
#: the mean bound where a same-colour object rests on the DLO and there is no reference run (mm)
TOUCHING_MEAN_BOUND_MM = 5.0
#: the share of the true centreline a tracker must cover, and its share of runs more accurate than the peer's
COVERAGE_BOUND, BEAT_PEER_SHARE = 0.99, 0.9
FAIL = "✗"


@dataclass(frozen=True)
class Table:
    name: str  # the block name in docs/results.md
    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""


def summaries(records) -> dict[tuple[str, str, str], RunSummary]:
    """(job, scenario, method) -> its RunSummary, in the records' order."""
    grouped = defaultdict(list)
    for r in records:
        grouped[(r.job, r.scenario, r.method)].append(r)
    return {key: summarise([FrameError(r.mean_mm, r.max_mm, r.coverage) for r in rs], [r.status for r in rs],
                           [r.amse_xy_cm2 for r in rs], [r.amse_xz_cm2 for r in rs], [r.latency_ms for r in rs])
            for key, rs in grouped.items()}


def within_bounds(s: RunSummary) -> bool:
    return s.lost == 0 and s.mean_mm <= MEAN_BOUND_MM and s.max_mm <= MAX_BOUND_MM


def _mm(value: float, digits: int = 2) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def picked(runs, scenario: str, method: str) -> list[RunSummary]:
    """The summaries of one scenario and method, one per job."""
    return [s for (_, s_name, m_name), s in runs.items() if s_name == scenario and m_name == method]


def _cells(runs, scenarios, method: str, show) -> list[str]:
    """One cell per scenario: `show(summaries of the jobs)`, "-" where there are none."""
    return [show(ss) if (ss := picked(runs, sc.name, method)) else "-" for sc in scenarios]


def _errors(ss) -> str:
    return f"{_mm(np.nanmean([s.mean_mm for s in ss]))} / {_mm(np.nanmax([s.max_mm for s in ss]), 1)}"


def _counts(ss) -> str:
    return f"{sum(s.tracked for s in ss)}/{sum(s.degraded for s in ss)}/{sum(s.lost for s in ss)}"


def headline(runs, scenarios, methods) -> Table:
    """Per method and scenario: the mean over the jobs of the run's mean error, and the worst max."""
    rows = []
    for m in methods:
        row = [m.name, *_cells(runs, scenarios, m.name, _errors)]
        mine = [(sc, s) for (j, s_name, m_name), s in runs.items() if m_name == m.name
                for sc in scenarios if sc.name == s_name]
        bounded = [s for sc, s in mine if sc.bounded]
        row.append(f"{np.mean([s.coverage for _, s in mine]):.3f}" if mine else "-")
        row.append(f"{sum(within_bounds(s) for s in bounded)}/{len(bounded)}")
        rows.append(tuple(row))
    return Table("headline", "Mean error / worst max error (mm) per method and scenario, over the jobs",
                 ("method", *(sc.name for sc in scenarios), "coverage",
                  f"runs within {MEAN_BOUND_MM:g} / {MAX_BOUND_MM:g} mm"),
                 tuple(rows), "mean: per job, the mean over frames of the mean distance of the tracked curve to the "
                              "true centreline, then averaged over the jobs; max: the largest distance in any frame "
                              "of any job; coverage: the share of the true centreline within 10 mm of the tracked "
                              "curve, over every run; the last column counts the runs (job x scenario, `touching` "
                              "without a reference excluded) within both bounds.")


def matrix(runs, jobs, scenarios, method: str, bounded_marks: bool) -> Table:
    """Job x scenario: mean / max (mm) of one method; FAIL where the default misses the bounds."""
    rows = []
    for job in jobs:
        row = [job]
        for sc in scenarios:
            s = runs.get((job, sc.name, method))
            if s is None:
                row.append("-")
                continue
            cell = f"{_mm(s.mean_mm)} / {_mm(s.max_mm, 1)}"
            if s.lost:
                cell += f" ({s.lost} lost)"
            if bounded_marks and sc.bounded and not within_bounds(s):
                cell += f" {FAIL}"
            row.append(cell)
        rows.append(tuple(row))
    mark = f"; {FAIL}: outside {MEAN_BOUND_MM:g} mm mean or {MAX_BOUND_MM:g} mm max" if bounded_marks else ""
    return Table(f"matrix-{method}", f"`{method}`: mean / max error (mm) per job and scenario{mark}",
                 ("job", *(sc.name for sc in scenarios)), tuple(rows))


def versus_peer(runs, jobs, scenarios) -> Table:
    """Where the default tracker is not both more accurate and faster than the CPD peer."""
    rows = []
    for job in jobs:
        for sc in scenarios:
            d, c = runs.get((job, sc.name, "default")), runs.get((job, sc.name, "cpd"))
            if d is None or c is None:
                continue
            better = d.mean_mm < c.mean_mm or not np.isfinite(c.mean_mm)
            faster = d.p50_ms < c.p50_ms
            if not (better and faster):
                rows.append((job, sc.name, _mm(d.mean_mm), _mm(c.mean_mm), f"{d.p50_ms:.1f}", f"{c.p50_ms:.1f}",
                             ("" if better else "less accurate") + ("" if faster else (", " if not better else "")
                                                                    + "slower")))
    wins = sum(1 for job in jobs for sc in scenarios
               if (job, sc.name, "default") in runs and (job, sc.name, "cpd") in runs) - len(rows)
    return Table("peer", f"Runs where `default` is not both more accurate and faster than `cpd` "
                         f"(it is in the other {wins})",
                 ("job", "scenario", "default mean mm", "cpd mean mm", "default p50 ms", "cpd p50 ms", "default is"),
                 tuple(rows) or (("none", "", "", "", "", "", ""),))


def criteria(runs, scenarios, method_names) -> Table:
    """Per tracker: how many runs meet each acceptance bound (the error bounds, the touching bound
    without a reference run, the coverage, a mean error below the CPD peer's on the same clouds)."""
    by_name = {sc.name: sc for sc in scenarios}
    rows = []
    for name in method_names:
        mine = {(j, s): v for (j, s, m), v in runs.items() if m == name and s in by_name}
        if not mine:
            continue
        bounded = [v for (_, s), v in mine.items() if by_name[s].bounded]
        touching = [v for (_, s), v in mine.items() if not by_name[s].bounded]
        covered = sum(v.coverage >= COVERAGE_BOUND for v in mine.values())
        peers = [(v, runs[(j, s, "cpd")]) for (j, s), v in mine.items() if (j, s, "cpd") in runs]
        beat = sum(v.mean_mm < c.mean_mm or not np.isfinite(c.mean_mm) for v, c in peers)
        rows.append((name, f"{sum(within_bounds(v) for v in bounded)}/{len(bounded)}",
                     f"{sum(v.lost == 0 and v.mean_mm <= TOUCHING_MEAN_BOUND_MM for v in touching)}/{len(touching)}",
                     f"{covered}/{len(mine)} (lowest {min(v.coverage for v in mine.values()):.3f})",
                     f"{beat}/{len(peers)} ({100.0 * beat / len(peers):.0f} %)" if peers else "-"))
    return Table("criteria", "Runs that meet each acceptance bound, per tracker",
                 ("tracker", f"within {MEAN_BOUND_MM:g} mm mean / {MAX_BOUND_MM:g} mm max",
                  f"touching without reference within {TOUCHING_MEAN_BOUND_MM:g} mm mean",
                  f"coverage >= {COVERAGE_BOUND:g}", "mean error below cpd's"),
                 tuple(rows), f"the bounds hold when every run meets the first three and at least "
                              f"{100 * BEAT_PEER_SHARE:.0f} % meet the last; runs: job x scenario, the same frames "
                              f"and clouds for every method.")


def amse(runs, jobs_meta, scenarios) -> Table:
    """Our AMSE next to the thesis's, where the thesis reports one: the thesis's pipeline and the
    default's tracker with the polynomials (the curve model, the default, has no fit residual)."""
    rows = []
    for job, experiment in jobs_meta:
        for sc in scenarios:
            ref = thesis_amse(job, experiment, sc.name)
            t, d = runs.get((job, sc.name, "thesis")), runs.get((job, sc.name, "polynomial"))
            if ref is None or t is None:
                continue
            label = sc.name if sc.name != occluded_scenario(job, experiment) else f"{sc.name} (thesis: with occlusion)"
            rows.append((job, label, f"{ref[0]:g} / {ref[1]:g}", f"{t.amse_xy_cm2:.3f} / {t.amse_xz_cm2:.3f}",
                         f"{d.amse_xy_cm2:.3f} / {d.amse_xz_cm2:.3f}" if d else "-"))
    return Table("amse", "AMSE_xy / AMSE_xz (cm², the fit residual) against the thesis (tables 6.4, 6.7, 6.10, 6.12)",
                 ("job", "scenario", "thesis", "`thesis` here", "`polynomial` here"), tuple(rows))


def timing(runs, records, jobs, methods) -> tuple[Table, Table]:
    """Time per frame: per method over every frame, and per job against the thesis's mean."""
    by_method = defaultdict(list)
    for r in records:
        by_method[r.method].append(r.latency_ms)
    rows = []
    for m in methods:
        lat = np.asarray(by_method.get(m.name, []), float)
        if lat.size:
            rows.append((m.name, f"{np.percentile(lat, 50):.2f}", f"{np.percentile(lat, 99):.2f}",
                         f"{lat.mean():.2f}", f"{lat.max():.1f}"))
    overall = Table("timing", "Time per frame, every job and scenario (ms, one core per worker)",
                    ("method", "p50", "p99", "mean", "max"), tuple(rows))
    per_job = []
    for job in jobs:
        clean = [r.latency_ms for r in records if r.job == job and r.method == "default" and r.scenario == "clean"]
        cpd = [r.latency_ms for r in records if r.job == job and r.method == "cpd" and r.scenario == "clean"]
        thesis_s = TIME_S.get(job, (None, None))[0]
        per_job.append((job, f"{thesis_s * 1e3:.0f}" if thesis_s else "-",
                        f"{np.mean(clean):.1f}" if clean else "-", f"{np.percentile(clean, 99):.1f}" if clean else "-",
                        f"{np.mean(cpd):.1f}" if cpd else "-"))
    versus = Table("timing-jobs", "Mean time per frame without occlusion (ms): the thesis's PC against this run",
                   ("job", "thesis (i7-12650H)", "default mean", "default p99", "cpd mean"), tuple(per_job))
    return overall, versus


def statuses(runs, scenarios, methods) -> Table:
    rows = tuple((m.name, *_cells(runs, scenarios, m.name, _counts)) for m in methods)
    return Table("status", "Frames tracked / degraded / lost, all jobs", ("method", *(sc.name for sc in scenarios)),
                 rows)


def text(table: Table) -> str:
    widths = [max(len(str(v)) for v in col) for col in zip(table.header, *table.rows)]
    line = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths))  # noqa: E731
    out = [table.title, line(table.header), line("-" * w for w in widths)]
    out += [line(r) for r in table.rows]
    return "\n".join(out)


def markdown(table: Table) -> str:
    out = [f"**{table.title}**", "", "| " + " | ".join(table.header) + " |",
           "|" + "|".join("---" for _ in table.header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in table.rows]
    if table.note:
        out += ["", table.note]
    return "\n".join(out)
