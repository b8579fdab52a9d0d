"""Polar plot of disturbance polygons in the paper's style (Fig. 3(b), 4(b)), to PNG."""

from collections.abc import Mapping, Sequence

import numpy as np

from sweeps.disturbance_polygon import polygon_area


def plot_disturbance_polygons(
    polygons: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
    path,
    *,
    title: str = "Disturbance polygons (max survived impulse, N s)",
) -> None:
    """Polar plot in the paper's style: one panel per case, the methods overlaid.

    ``polygons[case][method] = (directions_deg, max_impulses)``. The angle is the push
    direction of the paper (90 deg = +x, up in the panel; 0 deg = -y, to the right), so the
    panel is the robot seen from above, facing up.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(polygons)
    if not cases:
        raise ValueError("plot: no polygons to draw")
    fig, axes = plt.subplots(
        1, len(cases), subplot_kw={"projection": "polar"}, figsize=(4.6 * len(cases), 4.8)
    )
    axes = np.atleast_1d(axes)
    for ax, case in zip(axes, cases, strict=True):
        for method, (dirs, radii) in polygons[case].items():
            dirs = np.asarray(dirs, dtype=float)
            radii = np.asarray(radii, dtype=float)
            order = np.argsort(np.mod(dirs, 360.0))
            th = np.radians(np.append(dirs[order], dirs[order][0]))
            rr = np.append(radii[order], radii[order][0])
            area = polygon_area(dirs, radii)
            ax.plot(th, rr, marker="o", ms=3, lw=1.5, label=f"{method}: area {area:.0f}")
        ax.set_thetagrids(range(0, 360, 30))
        ax.set_rlabel_position(75.0)
        ax.set_title(case, pad=18)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=8)
    fig.suptitle(f"{title}; areas in (N s)^2")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.94))
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
