"""Write docs/results.md from the disturbance-polygon sweeps committed in results/.

    .venv/bin/python scripts/make_results_md.py           # (re)write docs/results.md
    .venv/bin/python scripts/make_results_md.py --check   # exit 1 if docs/results.md is stale

Every figure in docs/results.md comes from the trial CSVs (one row per trial): the vertex of
a (method, case, direction) is the largest impulse survived in its bisection, the smallest
fallen impulse gives its bracket, and the area is the shoelace area of
``polygon_area`` (the sweep's own function). Each vertex and area is checked against the
``<stem>_polygons.csv`` the sweep wrote beside the trials, so a CSV that does not replay to
its own polygons stops the script. The paper's figures are constants below, quoted beside
ours. LIPM sweeps (``results/dp_lipm_*.csv``) are picked up when they are committed.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from sweeps.disturbance_polygon import polygon_area  # noqa: E402

RESULTS = ROOT / "results"
from scripts.generated_doc import write_or_check  # noqa: E402

OUTPUT = ROOT / "docs" / "results.md"

# The code the committed whole-body results come from (its trials carry this fingerprint).
SOURCE_COMMIT = "5d15bcd"
SOURCE_FINGERPRINT = "42cba84b7adf7ed1"

METHOD_LABELS = {
    "proposed": "proposed",
    "proposed_dsp": "proposed with the DSP scaler",
    "cpmpc_khadiv": "2) CP-MPC [11] + stepping [24]",
    "cp_feedback_khadiv": "3) CP feedback [15] + stepping [24]",
    "zmp_mpc_stepping": "4) ZMP-MPC with dF [21] + our stepping",
    "no_stepping": "no stepping",
}
METHOD_NUMBERS = {"cpmpc_khadiv": 2, "cp_feedback_khadiv": 3, "zmp_mpc_stepping": 4}
FIG3B_METHODS = tuple(m for m in METHOD_LABELS if m != "proposed_dsp")
FIG3B_CASES = (("p70", "70 % left"), ("p50", "50 % left"), ("p30", "30 % left"))
# The paper's Fig. 3(b): the proposed method's area over method 2 and method 4, in %.
PAPER_OVER = {
    "cpmpc_khadiv": {"p70": 10.9, "p50": 17.2, "p30": 12.5},
    "zmp_mpc_stepping": {"p70": 55.8, "p50": 67.7, "p30": 52.7},
}
# The paper's Fig. 4(b): the scaler's gain at each nominal T_dsp [s], in %, and the area of
# the walk without the scaler against T_dsp = 0.3 s without it.
PAPER_SCALER_GAIN = {0.3: "+13.8 %", 0.2: "+10.1 %", 0.1: "+8.4 %"}
PAPER_VS_LONGEST = {0.3: "", 0.2: "-6.1 %", 0.1: "walking unstable"}

WHOLEBODY_COMMAND = (
    ".venv/bin/python examples/disturbance_polygon.py --backend wholebody "
    "--scenario examples/scenarios/push_recovery.yaml --setting full"
)
LIPM_COMMAND = ".venv/bin/python examples/disturbance_polygon.py --setting full"
# fingerprint -> commit of the whole-body quick-setting sweeps (the walking defaults with the
# swing leg's inertial feed-forward, every landing re-based, method 3 at the published K; the
# two commits differ only in the acceleration span at rates other than 2 ms)
WHOLEBODY_QUICK_SOURCES = {"891db46b2a82e600": "7b98133", "cffc97784de6a2ac": "a3e29dd"}
WHOLEBODY_QUICK_COMMAND = (
    ".venv/bin/python examples/disturbance_polygon.py --backend wholebody "
    "--scenario examples/scenarios/push_recovery.yaml --setting quick"
)

# The code the committed LIPM results come from (its trials carry this fingerprint): the CP
# form of the CP-MPC, dF_1 free in the frozen window, early stop off (a survived trial runs
# to the walk's end).
# the pushed forward walk (examples/scenarios/push_while_walking.yaml): fingerprint -> commit
WALK_QUICK_SOURCES = {"2cd582c0ca85a75e": "3bdbdc8"}
WALK_QUICK_STEM = "dp_wholebody_walk_quick_p70"
WALK_QUICK_COMMAND = (
    ".venv/bin/python examples/disturbance_polygon.py --backend wholebody "
    "--scenario examples/scenarios/push_while_walking.yaml --setting quick --cases p70 "
    f"--methods proposed,no_stepping --out results/{WALK_QUICK_STEM}"
)
# fingerprint -> commit; the two commits' LIPM blocks compute the same values (the changes
# between them were checked bit-identical on the LIPM Fig. 3(a) / 4(a) runs)
LIPM_SOURCES = {"93edc9328df21aea": "c5f546f", "6b33b3222ca78597": "3066947"}
# later LIPM grids: fingerprint -> (commit, what differs from the code of LIPM_SOURCES)
LIPM_LATER_SOURCES = {
    "018dddef4cfb6566": (
        "e707556",
        "method 3 at the published K = 1.4 / 1.3 (the grids above: 2.2) and early stop on "
        "(the LIPM's default since its 200-trial validation: a survived trial ends once "
        "recovered; no outcome changed in those trials: [decisions.md]"
        '(decisions.md#disturbance-polygons), "Early stop")',
    ),
    "23a0d9763c227bc0": (
        "f4c9917",
        "method 3 at the published K = 1.4 / 1.3 and early stop on, as at e707556, whose "
        "LIPM Fig. 3(a) and 4(a) examples print the same figures and draw the same plots, "
        "byte for byte",
    ),
}
# The LIPM paper grids on earlier code (the condensed CP-MPC, dF_1 pinned to F_fix in the
# frozen window), areas in (N s)^2 as quoted in README.md of commits d98f30f (70 % left),
# ddfd857 (30 % left) and fa81bef (50 % left, Fig. 4(b)); their trial CSVs were not committed.
PREVIOUS_LIPM_SOURCE = (
    "the code of commits ea6b231 to cb4c17e (the condensed CP-MPC, dF_1 pinned to F_fix in "
    "the frozen window), as quoted in README.md of commits d98f30f (70 % left), ddfd857 "
    "(30 % left) and fa81bef (50 % left, Fig. 4(b)); those trials were not committed"
)
PREVIOUS_LIPM_3B = {
    "proposed": {"p70": 9045, "p50": 10369, "p30": 9027},
    "cpmpc_khadiv": {"p70": 7154, "p50": 9488, "p30": 12653},
    "cp_feedback_khadiv": {"p70": 5991, "p50": 7745, "p30": 6556},
    "zmp_mpc_stepping": {"p70": 9498, "p50": 10323, "p30": 13820},
    "no_stepping": {"p70": 4376, "p50": 4921, "p30": 5803},
}
# Fig. 4(b) on that code: nominal T_dsp [s] -> (area without, with the DSP scaler).
PREVIOUS_LIPM_4B = {0.3: (9027, 8909), 0.2: (8472, 8429), 0.1: (7747, 7647)}


@dataclass
class Vertex:
    """One bisection's outcome: largest impulse survived, smallest fallen [N s]."""

    survived: float  # largest survived impulse [N s]; 0 if none survived
    fallen: float  # smallest fallen impulse [N s]; nan if none fell
    row: dict | None  # the trial row at ``survived`` (None if none survived)


@dataclass
class Sweep:
    """The trials of one committed sweep CSV, reduced to vertices and areas."""

    stem: str
    backend: str
    methods: tuple[str, ...]
    cases: tuple[str, ...]
    t_dsp: dict  # case -> nominal T_dsp [s] or None
    directions: tuple[float, ...]
    vertices: dict  # (method, case, direction) -> Vertex
    areas: dict  # (method, case) -> area [(N s)^2]
    trials: int
    trial_time_s: float  # sum of the trials' wall times [s]
    fingerprints: tuple[str, ...]
    low: float  # lowest impulse tried [N s]
    high: float  # highest impulse tried [N s]
    bracket: float  # largest (smallest fallen - largest survived) of the bracketed vertices


def _first_seen(values) -> tuple:
    return tuple(dict.fromkeys(values))


def read_sweep(csv_path: Path) -> Sweep:
    """Reduce a sweep's trial CSV to vertices and areas; check them against its polygons."""
    with csv_path.open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("survived") in ("0", "1")]
    if not rows:
        raise ValueError(f"{csv_path}: no finished trials")
    by_search: dict = defaultdict(list)
    for r in rows:
        by_search[(r["method"], r["case"], float(r["direction_deg"]))].append(r)
    vertices = {}
    for key, trials in by_search.items():
        ok = [t for t in trials if t["survived"] == "1"]
        bad = [float(t["impulse_Ns"]) for t in trials if t["survived"] == "0"]
        best = max(ok, key=lambda t: float(t["impulse_Ns"])) if ok else None
        vertices[key] = Vertex(
            survived=float(best["impulse_Ns"]) if best else 0.0,
            fallen=min(bad) if bad else math.nan,
            row=best,
        )
    methods = _first_seen(r["method"] for r in rows)
    cases = _first_seen(r["case"] for r in rows)
    directions = tuple(sorted({k[2] for k in vertices}))
    areas = {}
    for m in methods:
        for c in cases:
            radii = [vertices[(m, c, d)].survived for d in directions]
            areas[(m, c)] = polygon_area(directions, radii)
    t_dsp = {}
    for r in rows:
        t_dsp.setdefault(r["case"], float(r["t_dsp"]) if r["t_dsp"] else None)
    gaps = [v.fallen - v.survived for v in vertices.values() if v.row and v.fallen == v.fallen]
    sweep = Sweep(
        stem=csv_path.stem,
        backend=rows[0]["backend"],
        methods=methods,
        cases=cases,
        t_dsp=t_dsp,
        directions=directions,
        vertices=vertices,
        areas=areas,
        trials=len(rows),
        trial_time_s=sum(float(r["wall_s"]) for r in rows),
        fingerprints=_first_seen(r["fingerprint"] for r in rows),
        low=min(float(r["impulse_Ns"]) for r in rows),
        high=max(float(r["impulse_Ns"]) for r in rows),
        bracket=max(gaps) if gaps else math.nan,
    )
    check_against_polygons(sweep, csv_path.with_name(f"{csv_path.stem}_polygons.csv"))
    return sweep


def check_against_polygons(sweep: Sweep, path: Path) -> None:
    """The sweep's own vertices and areas (its _polygons.csv) must equal the replayed ones."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the sweep's polygons are missing")
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            key = (r["method"], r["case"], float(r["direction_deg"]))
            if r["status"] == "unfinished" or key not in sweep.vertices:
                raise ValueError(f"{path}: {key} is not finished in {sweep.stem}.csv")
            ours = sweep.vertices[key].survived
            area = sweep.areas[(r["method"], r["case"])]
            if abs(ours - float(r["max_impulse_Ns"])) > 1e-9 or abs(area - float(r["area"])) > 1e-6:
                raise ValueError(f"{path}: {key} does not replay to its vertex or area")


def pct(top: float, base: float) -> str:
    return f"{100.0 * (top / base - 1.0):+.1f} %" if base > 0 else "n/a"


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def vertex_text(v: Vertex) -> str:
    return "0" if v.row is None else f"{v.survived:.1f}"


def provenance(sweep: Sweep) -> str:
    hours = sweep.trial_time_s / 3600.0
    return (
        f"`results/{sweep.stem}.csv`: {sweep.trials} trials ({hours:.1f} h of trial time), "
        f"code fingerprint {', '.join(sweep.fingerprints)}."
    )


def setting_text(sweep: Sweep) -> str:
    return (
        f"{len(sweep.directions)} directions every "
        f"{sweep.directions[1] - sweep.directions[0]:g} deg; bisection from {sweep.low:g} to "
        f"{sweep.high:g} N s, ended at a bracket of at most {sweep.bracket:.2f} N s"
    )


def vertex_table(sweep: Sweep, label_rows) -> list[str]:
    """``label_rows``: (first columns, method, case) per row."""
    header_lead, rows_spec = label_rows
    header = header_lead + [f"{d:g}" for d in sweep.directions] + ["area"]
    rows = []
    for lead, m, c in rows_spec:
        cells = [vertex_text(sweep.vertices[(m, c, d)]) for d in sweep.directions]
        rows.append(lead + cells + [f"{sweep.areas[(m, c)]:.0f}"])
    return table(header, rows)


def fig3b_section(
    title: str, sweeps: dict, command: str, previous: dict | None = None
) -> list[str]:
    """Areas, the paper's ratios and vertices of the Fig. 3(b) grid (one sweep per case);
    ``previous`` ({method: {case: area}}): an earlier code's areas, in a column beside each
    case."""
    out = [f"## {title}", ""]
    cases = [(c, label) for c, label in FIG3B_CASES if c in sweeps]
    for c, label in cases:
        out.append(f"- {label}: {provenance(sweeps[c])}")
    first = sweeps[cases[0][0]]
    out += [
        "",
        f"Push at SSP 5 (left support), 0.2 s, {setting_text(first)}. Areas in (N s)^2. "
        f"Each case is printed (vertices to 0.01 N s, areas, ratios) and its plot "
        f"`results/<stem>.png` written by `{command} --cases <case> --out results/<stem>`, "
        "which replays the committed trials in seconds on the code that made them.",
        "",
    ]
    methods = [m for m in FIG3B_METHODS if all(m in sweeps[c].methods for c, _ in cases)]
    before = previous or {}

    def cells(ours, theirs):
        """One cell per case: ours, then (with ``previous``) the earlier code's."""
        out = []
        for c, _ in cases:
            out.append(ours(c))
            if previous is not None:
                out.append(theirs(c))
        return out

    def earlier_pct(top: str, base: str, c: str) -> str:
        if c not in before.get(top, {}) or c not in before.get(base, {}):
            return ""
        return pct(before[top][c], before[base][c])

    rows = [
        [METHOD_LABELS[m]]
        + cells(
            lambda c, m=m: f"{sweeps[c].areas[(m, c)]:.0f}",
            lambda c, m=m: f"{before[m][c]:.0f}" if c in before.get(m, {}) else "",
        )
        for m in methods
    ]
    for base, paper in PAPER_OVER.items():
        if base not in methods:
            continue
        row = cells(
            lambda c, base=base, paper=paper: (
                f"{pct(sweeps[c].areas[('proposed', c)], sweeps[c].areas[(base, c)])} "
                f"(paper {paper[c]:+.1f} %)"
            ),
            lambda c, base=base: earlier_pct("proposed", base, c),
        )
        rows.append([f"proposed over method {METHOD_NUMBERS[base]}"] + row)
    if "no_stepping" in methods:
        row = cells(
            lambda c: pct(sweeps[c].areas[("proposed", c)], sweeps[c].areas[("no_stepping", c)]),
            lambda c: earlier_pct("proposed", "no_stepping", c),
        )
        rows.append(["proposed over no stepping (not in the paper)"] + row)
    header = ["method"]
    for _, label in cases:
        header.append(label)
        if previous is not None:
            header.append(f"{label}, earlier code")
    out += table(header, rows)
    out += [
        "",
        "Vertices: the largest impulse survived [N s] per push direction (paper convention: "
        "90 deg pushes from back to front, +x; 0 deg towards -y); 0 = the lowest impulse fell.",
        "",
    ]
    for c, label in cases:
        s = sweeps[c]
        spec = ([f"{label}: method"], [([METHOD_LABELS[m]], m, c) for m in methods])
        out += vertex_table(s, spec) + [""]
    return out


def fig4b_section(
    title: str, sweep: Sweep, command: str, previous: dict | None = None
) -> list[str]:
    """Areas with and without the DSP scaler at each nominal T_dsp, vertices, shortest DSP;
    ``previous`` ({T_dsp: (area without, with the scaler)}): an earlier code's, beside them."""
    out = [f"## {title}", "", f"- {provenance(sweep)}", ""]
    out += [
        f"Push at SSP 5 (left support) with 30 % of the SSP left, 0.2 s, {setting_text(sweep)}. "
        f"Areas in (N s)^2. Printed with its plot `results/{sweep.stem}.png` by "
        f"`{command} --figure 4b --out results/{sweep.stem}`.",
        "",
    ]
    cases = sorted(sweep.cases, key=lambda c: -sweep.t_dsp[c])
    longest = sweep.areas[("proposed", cases[0])]
    rows = []
    for c in cases:
        t = sweep.t_dsp[c]
        off, on = sweep.areas[("proposed", c)], sweep.areas[("proposed_dsp", c)]
        versus = "" if c == cases[0] else pct(off, longest)
        paper_vs = PAPER_VS_LONGEST.get(t, "")
        row = [
            f"{t:g} s",
            f"{off:.0f}",
            f"{on:.0f}",
            f"{pct(on, off)} ({PAPER_SCALER_GAIN.get(t, 'n/a')})",
            f"{versus} ({paper_vs})" if versus else "",
        ]
        if previous is not None:
            earlier = previous.get(t)
            row.append("" if earlier is None else f"{earlier[0]:.0f} / {earlier[1]:.0f}")
            row.append("" if earlier is None else pct(earlier[1], earlier[0]))
        rows.append(row)
    header = [
        "nominal T_dsp",
        "without the scaler",
        "with the scaler",
        "scaler gain (paper)",
        f"without, vs {sweep.t_dsp[cases[0]]:g} s without (paper)",
    ]
    if previous is not None:
        header += ["earlier code: without / with", "earlier code: scaler gain"]
    out += table(header, rows) + ["", "Vertices [N s]:", ""]
    spec_rows = [
        ([f"{sweep.t_dsp[c]:g} s", on_off], m, c)
        for c in cases
        for m, on_off in (("proposed", "off"), ("proposed_dsp", "on"))
    ]
    out += vertex_table(sweep, (["nominal T_dsp", "scaler"], spec_rows))
    out += [
        "",
        "The shortest DSP the scaler commanded [s] in the trial at each vertex (CSV column "
        "`min_dsp_time`):",
        "",
    ]
    rows = []
    for c in cases:
        cells = []
        for d in sweep.directions:
            row = sweep.vertices[("proposed_dsp", c, d)].row
            value = "" if row is None else row.get("min_dsp_time", "")
            cells.append(f"{float(value):.3f}" if value else "")
        rows.append([f"{sweep.t_dsp[c]:g} s"] + cells)
    out += table(["nominal T_dsp"] + [f"{d:g}" for d in sweep.directions], rows)
    return out + [""]


def committed(results_dir: Path, pattern: str) -> dict:
    """{stem: Sweep} of the trial CSVs in ``results_dir`` matching ``pattern`` (not the
    polygons)."""
    paths = sorted(p for p in results_dir.glob(pattern) if not p.stem.endswith("_polygons"))
    return {p.stem: read_sweep(p) for p in paths}


def backend_sections(
    sweeps: dict,
    prefix: str,
    title: str,
    command: str,
    previous_3b: dict | None = None,
    previous_4b: dict | None = None,
) -> list[str]:
    out = []
    grid3 = fig3b_grid(sweeps, prefix)
    if grid3:
        out += fig3b_section(
            f"{title}: Fig. 3(b), the paper's grid", grid3, command, previous=previous_3b
        )
    if f"{prefix}4b_full" in sweeps:
        out += fig4b_section(
            f"{title}: Fig. 4(b), the paper's grid",
            sweeps[f"{prefix}4b_full"],
            command,
            previous=previous_4b,
        )
    return out


def fig3b_grid(sweeps: dict, prefix: str, setting: str = "full") -> dict:
    """{case: Sweep} of the committed Fig. 3(b) cases of a setting (full or quick)."""
    return {
        c: sweeps[f"{prefix}3b_{setting}_{c}"]
        for c, _ in FIG3B_CASES
        if f"{prefix}3b_{setting}_{c}" in sweeps
    }


def restricted_area(sweep: Sweep, method: str, case: str, directions) -> float | None:
    """The area of a sweep's polygon through its vertices at ``directions`` only (None when
    the sweep lacks one of them): a paper-grid sweep seen at the quick setting's directions."""
    if any((method, case, d) not in sweep.vertices for d in directions):
        return None
    radii = [sweep.vertices[(method, case, d)].survived for d in directions]
    return polygon_area(tuple(directions), radii)


def missing_commands(
    command: str, prefix: str, setting: str, grid3: dict, fig4b: Sweep | None
) -> list[str]:
    """The commands that sweep the cases of a setting (full or quick) not committed."""
    out = [
        f"{command} --cases {c} --out results/{prefix}3b_{setting}_{c}"
        for c, _ in FIG3B_CASES
        if c not in grid3
    ]
    if fig4b is None:
        out.append(f"{command} --figure 4b --out results/{prefix}4b_{setting}")
    return out


def quick_sections(sweeps: dict, prefix: str, title: str, command: str) -> list[str]:
    """The quick-setting sweeps (4 directions, 10 N s) of the current code, beside the
    committed paper grid's polygons through the same 4 directions (the earlier code's);
    ``sweeps``: {stem: Sweep} of the backend's committed CSVs."""
    full3, quick3 = fig3b_grid(sweeps, prefix), fig3b_grid(sweeps, prefix, "quick")
    quick4, full4 = sweeps.get(f"{prefix}4b_quick"), sweeps.get(f"{prefix}4b_full")
    out = []
    quick = list(quick3.values()) + ([quick4] if quick4 is not None else [])
    fingerprints = sorted({f for sweep in quick for f in sweep.fingerprints})
    if fingerprints:
        named = [
            f"commit {WHOLEBODY_QUICK_SOURCES[f]} (code fingerprint {f})"
            if f in WHOLEBODY_QUICK_SOURCES
            else f"code fingerprint {f}"
            for f in fingerprints
        ]
        same = (
            " (at 2 ms the two compute the same values: the main job's npz is bit-identical)"
            if len(named) > 1
            else ""
        )
        out += [
            f"## {title}: where the trials come from",
            "",
            "The quick-setting trials come from " + " and ".join(named) + same + ": the walking "
            "defaults of that code (the swing leg's inertial feed-forward, every landing "
            "re-based on the measured foot, method 3 at the published K = 1.4 / 1.3, dF_1 free "
            "in the frozen window, the CP form of the CP-MPC, 2 ms), on which every compared "
            "method passes the [walk criterion](decisions.md#walk-criterion). The quick "
            "setting has 4 directions and a 10 N s bisection, so its areas are not the paper "
            "grid's.",
            "",
        ]
    if quick3 or quick4 is not None:
        out += findings(quick3, quick4, "on the whole body in the quick setting")
        missing = missing_commands(command, prefix, "quick", quick3, quick4)
        if missing:
            out += [
                "Not swept yet on this code (20-30 min each on 2 cores; method 4's trials are "
                "the slowest); these commands run them and write the CSVs this script reads:",
                "",
                "```bash",
                *missing,
                "```",
                "",
            ]
    if quick3:
        first = next(iter(quick3.values()))
        previous = {}
        for c, grid in full3.items():
            for m in FIG3B_METHODS:
                area = restricted_area(grid, m, c, first.directions)
                if area is not None:
                    previous.setdefault(m, {})[c] = area
        out += fig3b_section(f"{title}: Fig. 3(b)", quick3, command, previous=previous or None)
        out += [
            '"Earlier code": the committed paper grid (above) through its vertices at the same '
            f"{len(first.directions)} directions, i.e. the quadrilateral of the 12-direction "
            "polygon; its vertices are bisected to 1 N s, these to 10 N s.",
            "",
        ]
    if quick4 is not None:
        previous = None
        if full4 is not None:
            previous = {}
            for c in full4.cases:
                off = restricted_area(full4, "proposed", c, quick4.directions)
                on = restricted_area(full4, "proposed_dsp", c, quick4.directions)
                if off is not None and on is not None:
                    previous[full4.t_dsp[c]] = (off, on)
        out += fig4b_section(f"{title}: Fig. 4(b)", quick4, command, previous=previous)
    return out


def joined(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def findings(grid3: dict, fig4b: Sweep | None, where: str = "on the LIPM") -> list[str]:
    """Which of the paper's Sec. VI-B claims the committed grids reproduce (``where``: on
    which model and setting), one sentence per claim, in plain words computed from the
    areas."""
    held, missed = [], []
    cases = [(c, label) for c, label in FIG3B_CASES if c in grid3]
    largest, trails = [], []
    for c, label in cases:
        areas = grid3[c].areas
        below = [
            f"method {n}"
            for m, n in METHOD_NUMBERS.items()
            if (m, c) in areas and areas[("proposed", c)] <= areas[(m, c)]
        ]
        if below:
            trails.append(f"at {label} the proposed method is not above {joined(below)}")
        else:
            largest.append(label)
    if largest:
        held.append(f"the proposed method has the largest area of the four at {joined(largest)}")
    missed += trails
    for base, paper in PAPER_OVER.items():
        above, not_above = [], []
        for c, label in cases:
            areas = grid3[c].areas
            if (base, c) not in areas:
                continue
            text = (
                f"{pct(areas[('proposed', c)], areas[(base, c)])} at {label} "
                f"(paper {paper[c]:+.1f} %)"
            )
            (above if areas[("proposed", c)] > areas[(base, c)] else not_above).append(text)
        for group, bucket in ((above, held), (not_above, missed)):
            if group:
                bucket.append(
                    f"the proposed method over method {METHOD_NUMBERS[base]}: {joined(group)}"
                )
    if fig4b is not None:
        cases = sorted(fig4b.cases, key=lambda c: -fig4b.t_dsp[c])
        gains = {
            fig4b.t_dsp[c]: (fig4b.areas[("proposed", c)], fig4b.areas[("proposed_dsp", c)])
            for c in cases
        }
        gain, loss = [], []
        for t, (off, on) in gains.items():
            text = f"{pct(on, off)} at {t:g} s (paper {PAPER_SCALER_GAIN.get(t, 'n/a')})"
            (gain if on > off else loss).append(text)
        for group, bucket in ((gain, held), (loss, missed)):
            if group:
                bucket.append(f"the DSP scaler's gain in area: {joined(group)}")
        longest = fig4b.t_dsp[cases[0]]
        for c in cases[1:]:
            t = fig4b.t_dsp[c]
            off, ref = fig4b.areas[("proposed", c)], fig4b.areas[("proposed", cases[0])]
            paper = PAPER_VS_LONGEST.get(t, "")
            if paper == "walking unstable":
                missed.append(
                    f"without the scaler the walk with a {t:g} s DSP stays up (area {off:.0f}, "
                    f"{pct(off, ref)} against {longest:g} s), where the paper's is unstable"
                )
            elif paper:
                (held if off < ref else missed).append(
                    f"without the scaler a {t:g} s DSP changes the area by {pct(off, ref)} "
                    f"against {longest:g} s (paper {paper})"
                )
    out = []
    if held:
        out.append(f"Reproduced {where}: " + "; ".join(held) + ".")
    if missed:
        out.append("Not reproduced: " + "; ".join(missed) + ".")
    return [" ".join(out), ""] if out else []


def earlier_only(grid3: dict, fig4b: Sweep | None) -> list[str]:
    """The earlier code's LIPM areas of the grids not committed on this code, beside the
    paper's figures."""
    out = []
    missing = [(c, label) for c, label in FIG3B_CASES if c not in grid3]
    if missing:
        rows = [
            [METHOD_LABELS[m]] + [f"{PREVIOUS_LIPM_3B[m][c]:.0f}" for c, _ in missing]
            for m in FIG3B_METHODS
        ]
        for base, paper in PAPER_OVER.items():
            rows.append(
                [f"proposed over method {METHOD_NUMBERS[base]}"]
                + [
                    f"{pct(PREVIOUS_LIPM_3B['proposed'][c], PREVIOUS_LIPM_3B[base][c])} "
                    f"(paper {paper[c]:+.1f} %)"
                    for c, _ in missing
                ]
            )
        out += [
            "Fig. 3(b) on the earlier code, the cases not committed on this code, areas in "
            "(N s)^2:",
            "",
            *table(["method"] + [f"{label}, earlier code" for _, label in missing], rows),
            "",
        ]
    if fig4b is None:
        longest = max(PREVIOUS_LIPM_4B)
        rows = []
        for t in sorted(PREVIOUS_LIPM_4B, reverse=True):
            off, on = PREVIOUS_LIPM_4B[t]
            versus = "" if t == longest else pct(off, PREVIOUS_LIPM_4B[longest][0])
            paper_vs = PAPER_VS_LONGEST.get(t, "")
            rows.append(
                [
                    f"{t:g} s",
                    f"{off:.0f}",
                    f"{on:.0f}",
                    f"{pct(on, off)} ({PAPER_SCALER_GAIN.get(t, 'n/a')})",
                    f"{versus} ({paper_vs})" if versus else "",
                ]
            )
        header = [
            "nominal T_dsp",
            "without the scaler",
            "with the scaler",
            "scaler gain (paper)",
            f"without, vs {longest:g} s without (paper)",
        ]
        out += [
            "Fig. 4(b) on the earlier code (30 % left), areas in (N s)^2:",
            "",
            *table(header, rows),
            "",
        ]
    return out


def lipm_sections(results_dir: Path) -> list[str]:
    """The LIPM part: where the trials come from, the paper's claims they reproduce, the
    commands of the grids not committed, then the grids beside the earlier code's areas."""
    prefix = "dp_lipm_"
    sweeps = committed(results_dir, f"{prefix}*.csv")
    grid3 = fig3b_grid(sweeps, prefix)
    fig4b = sweeps.get(f"{prefix}4b_full")
    commands = missing_commands(LIPM_COMMAND, prefix, "full", grid3, fig4b)
    out = ["## LIPM", ""]
    if not sweeps:
        return out + [
            "The LIPM grids are not committed. These commands run them (500-720 trials and "
            "1.5-3 h each on one core, early stop off) and write the CSVs this script reads:",
            "",
            "```bash",
            *commands,
            "```",
            "",
        ]
    everything = sorted({f for sweep in sweeps.values() for f in sweep.fingerprints})
    later = [f for f in everything if f in LIPM_LATER_SOURCES]
    fingerprints = [f for f in everything if f not in LIPM_LATER_SOURCES]
    stems: dict[str, list[str]] = {}  # fingerprint -> CSVs, in the sweeps' order
    for sweep in sweeps.values():
        for f in sweep.fingerprints:
            stems.setdefault(f, []).append(f"`results/{sweep.stem}.csv`")
    later_text = "".join(
        f" {', '.join(stems[f])} come{'s' if len(stems[f]) == 1 else ''} from the code of commit "
        f"{LIPM_LATER_SOURCES[f][0]} (code fingerprint {f}): the same blocks with "
        f"{LIPM_LATER_SOURCES[f][1]}."
        for f in later
    )
    if fingerprints and all(f in LIPM_SOURCES for f in fingerprints):
        named = [
            f"commit {LIPM_SOURCES[f]} ({', '.join(csvs)}, code fingerprint {f})"
            for f, csvs in stems.items()
            if f in LIPM_SOURCES
        ]
        source = "The LIPM trials come from the code of " + " and of ".join(named)
        if len(set(fingerprints)) > 1:
            source += (
                "; the LIPM blocks of those commits compute the same values (the changes "
                "between them keep every operation; the LIPM Fig. 3(a) and 4(a) examples print "
                "the same figures)"
            )
    else:
        source = f"The LIPM trials carry the code fingerprint {', '.join(fingerprints)}"
    out += [
        f"{source}: the CP form of the CP-MPC, dF_1 free in the frozen window (the default, "
        "[dF_1 in the frozen window](decisions.md#df_1-in-the-frozen-window)), early stop "
        "off (the default: a survived trial runs to the walk's end). "
        'Beside each of their figures stand the paper\'s and, as "earlier code", the areas '
        f"of the same grids on {PREVIOUS_LIPM_SOURCE}.{later_text}",
        "",
        *findings(grid3, fig4b),
    ]
    if commands:
        out += [
            "Not committed yet on this code; these commands run them (500-720 trials and "
            "1.5-3 h each on one core) and write the CSVs this script reads:",
            "",
            "```bash",
            *commands,
            "```",
            "",
        ]
        out += earlier_only(grid3, fig4b)
    return out + backend_sections(
        sweeps,
        prefix,
        "LIPM",
        LIPM_COMMAND,
        previous_3b=PREVIOUS_LIPM_3B,
        previous_4b=PREVIOUS_LIPM_4B,
    )


def walking_section(sweeps: dict, prefix: str) -> list[str]:
    """The quick-setting polygon of the forward walk (0.1 m per step), beside the walk in
    place's quick polygon of the same case when it is committed."""
    walk = sweeps.get(WALK_QUICK_STEM)
    title = "## Whole body, quick setting: pushed while walking forward"
    if walk is None:
        return [title, "", "Not swept yet; this command runs it:", "", "```bash",
                WALK_QUICK_COMMAND, "```", ""]  # fmt: skip
    in_place = fig3b_grid(sweeps, prefix, "quick").get("p70")
    named = [
        f"commit {WALK_QUICK_SOURCES[f]} (code fingerprint {f})"
        if f in WALK_QUICK_SOURCES
        else f"code fingerprint {f}"
        for f in walk.fingerprints
    ]
    out = [
        title,
        "",
        "The walk of `examples/scenarios/push_while_walking.yaml`: 0.1 m per step forward with "
        "the footholds on the world plan ([decisions.md](decisions.md#walking-where-told)), "
        f"pushed at SSP 5 (left support) with 70 % of the SSP left. Trials from "
        f"{joined(named)}; {setting_text(walk)}. {provenance(walk)} Written by `"
        f"{WALK_QUICK_COMMAND}`.",
        "",
    ]
    rows, header = [], ["method", "area, walking forward"]
    if in_place is not None:
        header.append("area, walking in place (above)")
    for m in walk.methods:
        row = [METHOD_LABELS.get(m, m), f"{walk.areas[(m, 'p70')]:.0f}"]
        if in_place is not None:
            area = in_place.areas.get((m, "p70"))
            row.append("n/a" if area is None else f"{area:.0f}")
        rows.append(row)
    if {"proposed", "no_stepping"} <= set(walk.methods):
        base = walk.areas[("no_stepping", "p70")]
        row = ["proposed over no stepping", pct(walk.areas[("proposed", "p70")], base)]
        if in_place is not None and ("proposed", "p70") in in_place.areas:
            row.append(
                pct(in_place.areas[("proposed", "p70")], in_place.areas[("no_stepping", "p70")])
            )
        rows.append(row)
    out += table(header, rows) + [""]
    spec = [([METHOD_LABELS.get(m, m)], m, "p70") for m in walk.methods]
    out += vertex_table(walk, (["method"], spec)) + [""]
    return out


def render(results_dir: Path = RESULTS) -> str:
    """The text of docs/results.md for the sweeps in ``results_dir``."""
    out = [
        "# Results",
        "",
        "<!-- generated by scripts/make_results_md.py from results/*.csv: do not edit -->",
        "",
        "Disturbance polygons (paper Sec. VI-B, Fig. 3(b) and 4(b)) from the sweeps committed "
        "in `results/`. This file is written by `.venv/bin/python scripts/make_results_md.py`; "
        "`tests/test_docs.py` fails when it differs from what the script prints, so no figure "
        "here can drift from the CSVs. How the vertices, areas and survival are defined: "
        "[decisions.md](decisions.md#disturbance-polygons).",
        "",
        f"The whole-body trials come from commit {SOURCE_COMMIT} (code fingerprint "
        f"{SOURCE_FINGERPRINT} in their `fingerprint` column). A sweep replays only rows whose "
        "fingerprint matches the current code, so on later code the commands below simulate "
        "the trials again (hours on 2 cores) instead of replaying them.",
        "",
    ]
    wholebody = committed(results_dir, "dp_wholebody_*.csv")
    out += backend_sections(wholebody, "dp_wholebody_", "Whole body", WHOLEBODY_COMMAND)
    out += quick_sections(
        wholebody, "dp_wholebody_", "Whole body, quick setting", WHOLEBODY_QUICK_COMMAND
    )
    out += walking_section(wholebody, "dp_wholebody_")
    out += lipm_sections(results_dir)
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/results.md is stale")
    args = p.parse_args(argv)
    return write_or_check(
        OUTPUT, render(), check=args.check, root=ROOT, command="scripts/make_results_md.py"
    )


if __name__ == "__main__":
    sys.exit(main())
