"""Pictures written by the agent's commands: GIF animations of real frames, and a line plot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from schemalang.fileio import atomic_write_bytes


def write_gif(
    path: str | Path, frames: Sequence[np.ndarray], fps: int = 30, scale: int = 2
) -> None:
    """An animated GIF of RGB frames (H x W x 3 uint8), enlarged ``scale`` times, atomically."""
    import io

    from PIL import Image

    if not frames:
        raise ValueError("no frames to write")
    images = [
        Image.fromarray(np.kron(f, np.ones((scale, scale, 1), dtype=np.uint8))) for f in frames
    ]
    buffer = io.BytesIO()
    images[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=max(1, round(1000 / fps)),
        loop=0,
    )
    atomic_write_bytes(path, buffer.getvalue())


def write_line_plot(
    path: str | Path,
    series: dict[str, list[tuple[float, float]]],
    width: int = 640,
    height: int = 400,
) -> None:
    """A plain PNG line plot of named (x, y) series, with the axis ranges written on it."""
    import io

    from PIL import Image, ImageDraw

    points = [p for values in series.values() for p in values]
    if not points:
        raise ValueError("nothing to plot")
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    x0, x1 = min(xs), max(max(xs), min(xs) + 1)
    y0 = min(*ys, 0.0)
    y1 = max(max(ys), y0 + 1)
    margin = 50
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)

    def at(x: float, y: float) -> tuple[float, float]:
        u = margin + (x - x0) / (x1 - x0) * (width - 2 * margin)
        v = height - margin - (y - y0) / (y1 - y0) * (height - 2 * margin)
        return u, v

    draw.line([at(x0, y0), at(x1, y0)], fill="black")
    draw.line([at(x0, y0), at(x0, y1)], fill="black")
    draw.text((margin, height - margin + 8), f"frames {x0:g} .. {x1:g}", fill="black")
    draw.text((4, margin - 20), f"score {y0:g} .. {y1:g}", fill="black")
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"]
    for i, (name, values) in enumerate(series.items()):
        colour = colours[i % len(colours)]
        line = [at(x, y) for x, y in sorted(values)]
        if len(line) > 1:
            draw.line(line, fill=colour, width=2)
        for u, v in line:
            draw.ellipse([u - 3, v - 3, u + 3, v + 3], fill=colour)
        draw.text((width - margin - 150, margin + 14 * i), name, fill=colour)
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    atomic_write_bytes(path, buffer.getvalue())
