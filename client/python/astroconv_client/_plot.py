"""The focal-plane picture of a prediction (matplotlib, Debian's python3-matplotlib)."""

from __future__ import annotations

from typing import Optional


def plot(prediction, ax=None, *, info=None, title: Optional[str] = None):
    """Draws `prediction` (a Prediction) on `ax` (a new figure's when None) and returns the axes:
    each target coloured by its robot's predicted P(converge) (colour bar), robots predicted not
    to converge ringed in red, and with `info` (Client.info()) the robot bases and each target's
    link to its robot. The title names the bundle and the predicted rate unless `title` is given.
    Save it with ax.figure.savefig("map.png")."""
    import matplotlib

    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(8, 8))
    p = prediction
    if info is not None:
        bases = {b.robot_id: (b.x_mm, b.y_mm) for b in info.bases}
        bx = [bases[int(i)][0] for i in p.robot_id if int(i) in bases]
        by = [bases[int(i)][1] for i in p.robot_id if int(i) in bases]
        ax.scatter(bx, by, s=6, c="0.55", marker="o", linewidths=0, label="robot base", zorder=1)
        segments = [[bases[int(i)], (x, y)] for i, x, y in zip(p.robot_id, p.x_mm, p.y_mm)
                    if int(i) in bases]
        ax.add_collection(matplotlib.collections.LineCollection(
            segments, colors="0.8", linewidths=0.5, zorder=0))
    points = ax.scatter(p.x_mm, p.y_mm, c=p.probability, cmap="RdYlGn", vmin=0.0, vmax=1.0,
                        s=14, linewidths=0, label="target (colour: P(converge))", zorder=2)
    stuck = ~p.converges
    ax.scatter(p.x_mm[stuck], p.y_mm[stuck], s=70, facecolors="none", edgecolors="red",
               linewidths=1.0, label="predicted not to converge (%d)" % int(stuck.sum()),
               zorder=3)
    ax.figure.colorbar(points, ax=ax, fraction=0.046, pad=0.04, label="P(converge)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title is None:
        title = "bundle %s: predicted rate %.3f (%d of %d robots converge)" % (
            p.bundle_id, p.rate, p.converging, p.robots_total)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=8, frameon=False)
    return ax
