"""The focal-plane map of a prediction (matplotlib), drawn from the description astroconv-client's
`predict --map` uses too (map_style.txt, from client/map_style.txt)."""

import os
from typing import Optional

import numpy as np

_STYLE_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "map_style.txt")


def map_style(path: str = _STYLE_FILE) -> dict:
    """The map's description: {key: value} of map_style.txt ("colour_stops" as [(stop, colour)])."""
    style = {}
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            key, sep, value = line.partition("=")
            if not sep:
                raise ValueError("%s: not 'key = value': %r" % (path, line))
            style[key.strip()] = value.strip()
    style["colour_stops"] = [(float(s.split()[0]), s.split()[1])
                             for s in style["colour_stops"].split(",")]
    return style


def plot(prediction, ax=None, *, info=None, title: Optional[str] = None):
    """Draws `prediction` (a Prediction) on `ax` (a new figure's when None) and returns the axes:
    each target coloured by its robot's predicted P(converge) (colour bar), robots predicted not
    to converge ringed, offline robots as squares, and with `info` (Client.info()) the robot
    bases, each target's link to its robot and the fiducials. The title names the bundle and the
    predicted rate unless `title` is given. Save it with ax.figure.savefig("map.png")."""
    import matplotlib
    from matplotlib.colors import LinearSegmentedColormap

    st = map_style()
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(8, 8))
    ax.set_facecolor(st["background"])
    p = prediction
    offline = p.offline if p.offline is not None else np.zeros(p.robot_id.shape, dtype=bool)
    moving = ~offline
    if info is not None:
        bases = {b.robot_id: (b.x_mm, b.y_mm) for b in info.bases}
        bx = [bases[int(i)][0] for i in p.robot_id if int(i) in bases]
        by = [bases[int(i)][1] for i in p.robot_id if int(i) in bases]
        ax.scatter(bx, by, s=6, c=st["base_colour"], marker="o", linewidths=0,
                   label=st["base_label"], zorder=1)
        segments = [[bases[int(i)], (x, y)] for i, x, y in zip(p.robot_id, p.x_mm, p.y_mm)
                    if int(i) in bases]
        ax.add_collection(matplotlib.collections.LineCollection(
            segments, colors=st["link_colour"], linewidths=0.5, zorder=0))
        if len(info.fiducials):
            ax.scatter([f.x_mm for f in info.fiducials], [f.y_mm for f in info.fiducials], s=14,
                       c=st["fiducial_colour"], marker="x", linewidths=1.0,
                       label=st["fiducial_label"], zorder=2)
    cmap = LinearSegmentedColormap.from_list("astroconv", st["colour_stops"])
    points = ax.scatter(p.x_mm[moving], p.y_mm[moving], c=p.probability[moving], cmap=cmap,
                        vmin=0.0, vmax=1.0, s=14, linewidths=0, label=st["target_label"],
                        zorder=2)
    stuck = ~p.converges & moving
    ax.scatter(p.x_mm[stuck], p.y_mm[stuck], s=70, facecolors="none",
               edgecolors=st["stuck_colour"], linewidths=1.0,
               label=st["stuck_label"].format(n=int(stuck.sum())), zorder=3)
    if offline.any():
        ax.scatter(p.x_mm[offline], p.y_mm[offline], s=30, c=st["offline_colour"], marker="s",
                   linewidths=0, label=st["offline_label"].format(n=int(offline.sum())),
                   zorder=3)
    ax.figure.colorbar(points, ax=ax, fraction=0.046, pad=0.04, label=st["colour_scale"])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title is None:
        title = st["title"].format(label=p.label or "assignment", rate="%.3f" % p.rate,
                                   converging=p.converging, total=p.robots_total,
                                   bundle=p.bundle_id)
    ax.set_title(title, fontsize=9, color=st["text_colour"])
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=8, frameon=False)
    return ax
