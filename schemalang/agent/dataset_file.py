"""A :class:`~schemalang.solver.rows.Dataset` as an ``.npz`` file (checkpoints, parallel parts)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from schemalang.fileio import atomic_write_npz
from schemalang.solver.rows import Dataset, Window
from schemalang.solver.windows import WindowMatrix


def save_dataset(ds: Dataset, path: Path, compress: bool = True) -> None:
    lengths = np.array([len(b) for b in ds.bags], dtype=np.int64)
    arrays = dict(
        narrow_windows=ds.windows.narrow,
        wide_windows=ds.windows.wide,
        wide_row=ds.windows.wide_row,
        actions=ds.actions,
        outcome_row=ds.outcome_row,
        outcome_type=ds.outcome_type,
        outcome_count=ds.outcome_count,
        type_attrs=ds.type_attrs,
        window=np.array(_window_fields(ds.window)),
        wide_attributes=ds.wide_attributes,
        bag_rows=np.concatenate(ds.bags) if ds.bags else np.zeros(0, np.int64),
        bag_lengths=lengths,
        step_rewards=ds.step_rewards,
        quiet_rows=ds.quiet_rows,
        counts=np.array([ds.transitions, ds.occurrences, ds.excluded_steps, ds.masked_cells]),
    )
    atomic_write_npz(path, arrays, compress)


def _window_fields(w: Window) -> list[int]:
    return [w.radius, w.arm_x, w.arm_y, w.rows_reach, w.wide_x, w.wide_y]


def load_dataset(path: Path) -> Dataset:
    with np.load(path) as data:
        split = np.cumsum(data["bag_lengths"])[:-1]
        counts = [int(x) for x in data["counts"]] + [0]  # older files have no masked count
        window = Window(*(int(x) for x in data["window"]))
        if "windows" in data:  # a checkpoint from before windows were stored in two parts
            windows = WindowMatrix.from_full(data["windows"], window.narrow_size)
        else:
            windows = WindowMatrix(
                data["narrow_windows"],
                data["wide_windows"],
                data["wide_row"],
                len(window.offsets()[0]),
            )
        bags = list(np.split(data["bag_rows"], split)) if len(data["bag_lengths"]) else []
        step_rewards = data["step_rewards"]
        if "quiet_rows" in data:
            quiet_rows = data["quiet_rows"]
        else:  # a checkpoint from before unrewarded steps were kept as one set of rows
            quiet_rows = np.zeros(windows.n_rows, dtype=bool)
            for bag, reward in zip(bags, step_rewards, strict=True):
                quiet_rows[bag] |= reward == 0
            bags = [b for b, r in zip(bags, step_rewards, strict=True) if r]
            step_rewards = step_rewards[step_rewards != 0]
        return Dataset(
            windows=windows,
            actions=data["actions"],
            outcome_row=data["outcome_row"],
            outcome_type=data["outcome_type"],
            outcome_count=data["outcome_count"],
            type_attrs=data["type_attrs"],
            window=window,
            wide_attributes=data["wide_attributes"],
            bags=bags,
            step_rewards=step_rewards,
            quiet_rows=quiet_rows,
            transitions=counts[0],
            occurrences=counts[1],
            excluded_steps=counts[2],
            masked_cells=counts[3],
        )
