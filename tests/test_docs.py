"""The generated docs equal their generators' output, and the README names only real paths."""

import csv
import importlib.util
import re
import sys
from pathlib import Path

import pytest

from sweeps.backends import SyntheticBackend
from sweeps.disturbance_polygon import SweepCase, SweepSpec, polygon_area
from sweeps.runner import run_sweep

ROOT = Path(__file__).resolve().parents[1]


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


results_md = load_script("make_results_md")
rate_polygons = load_script("compare_rate_polygons")


def test_results_md_is_generated_from_results():
    text = (ROOT / "docs" / "results.md").read_text()
    assert text == results_md.render(), "docs/results.md is stale: run scripts/make_results_md.py"


def synthetic_sweep(tmp_path: Path, stem: str, backend: SyntheticBackend | None = None):
    """A small synthetic sweep written as the example writes it (trials + polygons)."""
    spec = SweepSpec(
        methods=("proposed", "cpmpc_khadiv", "zmp_mpc_stepping"),
        cases=(SweepCase(name="p70", fraction_left=0.7),),
        directions_deg=(0.0, 90.0, 180.0, 270.0),
        impulse_low=5.0,
        impulse_high=125.0,
        tolerance=10.0,
    )
    csv_path = tmp_path / f"{stem}.csv"
    outcome = run_sweep(
        backend or SyntheticBackend(), spec, csv_path=csv_path, executor="serial", progress=False
    )
    outcome.write_polygons_csv(tmp_path / f"{stem}_polygons.csv")
    return csv_path, outcome


def test_results_script_replays_a_sweep_to_its_polygons(tmp_path):
    csv_path, outcome = synthetic_sweep(tmp_path, "dp_lipm_3b_full_p70")
    sweep = results_md.read_sweep(csv_path)
    for (method, case), area in outcome.areas().items():
        assert sweep.areas[(method, case)] == pytest.approx(area, abs=1e-9)
        dirs, radii = outcome.polygons()[case][method]
        assert polygon_area(dirs, radii) == pytest.approx(sweep.areas[(method, case)])
    text = results_md.render(tmp_path)
    assert "## LIPM: Fig. 3(b), the paper's grid" in text
    area = outcome.areas()[("proposed", "p70")]
    assert f"| proposed | {area:.0f} |" in text


def test_results_script_puts_a_quick_sweep_beside_the_full_grids_quadrilateral(tmp_path):
    """A whole-body quick sweep's areas stand beside the paper grid's polygon through the same
    4 directions (here the same synthetic sweep, so both columns agree)."""
    _, quick = synthetic_sweep(tmp_path, "dp_wholebody_3b_quick_p70")
    full_csv, _ = synthetic_sweep(tmp_path, "dp_wholebody_3b_full_p70")
    full = results_md.read_sweep(full_csv)
    area = quick.areas()[("proposed", "p70")]
    square = results_md.restricted_area(full, "proposed", "p70", (0.0, 90.0, 180.0, 270.0))
    assert square == pytest.approx(area)
    assert results_md.restricted_area(full, "proposed", "p70", (0.0, 45.0)) is None
    text = results_md.render(tmp_path)
    assert "## Whole body, quick setting: Fig. 3(b)" in text
    assert f"| proposed | {area:.0f} | {square:.0f} |" in text
    assert "--cases p50 --out results/dp_wholebody_3b_quick_p50" in text  # not swept yet


def test_results_script_refuses_a_sweep_that_does_not_match_its_polygons(tmp_path):
    csv_path, _ = synthetic_sweep(tmp_path, "dp_lipm_3b_full_p70")
    polygons = tmp_path / "dp_lipm_3b_full_p70_polygons.csv"
    rows = list(csv.DictReader(polygons.open()))
    rows[0]["max_impulse_Ns"] = str(float(rows[0]["max_impulse_Ns"]) + 1.0)
    with polygons.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with pytest.raises(ValueError, match="does not replay"):
        results_md.read_sweep(csv_path)


def test_rate_comparison_matches_trial_for_trial_and_shows_a_moved_vertex(tmp_path):
    """Two sweeps of one backend agree trial for trial; a backend whose method 2 holds 12 %
    less moves that method's vertices (and outcomes), and only that method's."""
    fast, _ = synthetic_sweep(tmp_path, "rates_wholebody_quick_p70_2ms")
    slow, _ = synthetic_sweep(tmp_path, "rates_wholebody_quick_p70_0p5ms")
    assert rate_polygons.default_pairs(tmp_path) == [(fast, slow)]
    for row in rate_polygons.compare(fast, slow):
        assert row[2] == row[3] and row[4] == row[5], row  # vertices, areas
        shared = int(row[7].split(" of ")[1])
        assert shared > 0 and row[7] == f"{shared} of {shared}", row
        assert row[8].startswith("0 "), row
    weaker = SyntheticBackend()
    weaker.scales["cpmpc_khadiv"] *= 0.88
    other, _ = synthetic_sweep(tmp_path, "other_p70", backend=weaker)
    rows = {row[0]: row for row in rate_polygons.compare(fast, other)}
    assert rows["proposed"][2] == rows["proposed"][3]
    moved = rows["cpmpc_khadiv"]
    assert moved[2] != moved[3] and float(moved[5]) < float(moved[4])
    same, shared = (int(v) for v in moved[7].split(" of "))
    assert same < shared
    assert float(moved[8].split()[0]) > 0.0


def test_readme_is_a_front_door():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):  # markdown links
        if not target.startswith("http"):
            assert (ROOT / target).exists(), f"README links to a missing {target}"
    for path in re.findall(r"`((?:[\w.-]+/)+[\w.-]+\.\w+)`", text):  # paths in backticks
        if not path.startswith(("out/", ".venv/", "/")):
            assert (ROOT / path).exists(), f"README names a missing {path}"


def test_signals_md_is_generated_from_the_diagrams():
    signals_md = load_script("make_signals_md")
    text = (ROOT / "docs" / "signals.md").read_text()
    assert text == signals_md.render(), "docs/signals.md is stale: run scripts/make_signals_md.py"


def test_readme_headline_numbers_are_in_results_md():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Results", 1)[1].split("\n## ", 1)[0]
    results = (ROOT / "docs" / "results.md").read_text()
    numbers = re.findall(r"[+-]?\d+\.\d+ %|\b\d{4,5}\b", section)
    assert numbers
    for number in numbers:
        assert number.split(" ")[0].lstrip("+") in results, f"README's {number} not in results.md"


def heading_anchors(text: str) -> set[str]:
    """GitHub's anchors of a markdown file's headings."""
    headings = re.findall(r"^#+ (.*)$", text, re.MULTILINE)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in headings}


def test_doc_links_resolve():
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for source in files:
        for target in re.findall(r"\]\(([^)]+)\)", source.read_text()):
            if target.startswith("http"):
                continue
            path, _, anchor = target.partition("#")
            linked = (source.parent / path).resolve() if path else source
            assert linked.exists(), f"{source.name} links to a missing {target}"
            if anchor and linked.suffix == ".md":
                anchors = heading_anchors(linked.read_text())
                assert anchor in anchors, f"{source.name}: no heading for {target}"
