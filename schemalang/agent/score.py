"""One-step prediction quality of a model on fresh transitions of an environment.

For each attribute, an *event* is a cell whose value changes between t and t+1. Precision is the
share of predicted changes that happened, recall the share of changes that were predicted; for
each reward, the same over steps. Transitions no entity state can predict (the step after a
speed-up or after a respawn) are excluded and counted; in a respawn step, only the cells the
random draw filled (the new ball) are left out.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from schemalang.agent.collect import transitions
from schemalang.network import Network


@dataclass
class Counts:
    tp: int = 0
    fp: int = 0
    fn: int = 0

    @property
    def precision(self) -> float | None:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else None

    @property
    def recall(self) -> float | None:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else None

    def to_json(self) -> dict:
        return {
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "precision": self.precision,
            "recall": self.recall,
        }


@dataclass
class ScoreReport:
    transitions: int = 0
    excluded: int = 0
    masked_cells: int = 0
    exact: int = 0
    attributes: dict[str, Counts] = field(default_factory=dict)
    rewards: dict[str, Counts] = field(default_factory=dict)

    @property
    def exact_share(self) -> float:
        return self.exact / self.transitions if self.transitions else 0.0

    def to_json(self) -> dict:
        return {
            "transitions": self.transitions,
            "excluded_unpredictable": self.excluded,
            "masked_cells": self.masked_cells,
            "exact_share": self.exact_share,
            "attributes": {
                k: c.to_json() for k, c in self.attributes.items() if c.tp + c.fp + c.fn
            },
            "rewards": {k: c.to_json() for k, c in self.rewards.items()},
        }


def score(
    network: Network,
    env_name: str,
    frames: int,
    seed: int,
    policy: str = "track",
    deterministic: bool = False,
    progress: Callable[[int], None] | None = None,
) -> ScoreReport:
    """Measure one-step prediction on ``frames`` transitions (see the module docstring)."""
    n_attr = len(network.attributes)
    tp, fp, fn = (np.zeros(n_attr, dtype=np.int64) for _ in range(3))
    reward_counts = {name: Counts() for name in network.rewards}
    report = ScoreReport()
    done = 0
    for item in transitions(env_name, frames, seed, policy, deterministic):
        if item is None:
            continue
        done += 1
        if progress and done % 1000 == 0:
            progress(done)
        if not item.predictable:
            report.excluded += 1
            continue
        predicted, rewards = network.predict(item.state, item.action)
        actual_change = item.next_state != item.state
        predicted_change = predicted != item.state
        if item.masked is not None and item.masked.size:  # filled by a random draw
            rows, cols = np.divmod(item.masked, item.state.shape[2])
            actual_change[:, rows, cols] = predicted_change[:, rows, cols] = False
            report.masked_cells += int(item.masked.size)
        tp += (actual_change & predicted_change).sum(axis=(1, 2))
        fp += (predicted_change & ~actual_change).sum(axis=(1, 2))
        fn += (actual_change & ~predicted_change).sum(axis=(1, 2))
        report.transitions += 1
        report.exact += bool(np.array_equal(predicted_change, actual_change))
        for k, name in enumerate(network.rewards):
            actual = np.sign(item.reward) == np.sign(network.reward_values[k])
            counts = reward_counts[name]
            counts.tp += int(rewards[k] and actual)
            counts.fp += int(rewards[k] and not actual)
            counts.fn += int(actual and not rewards[k])
    report.attributes = {
        name: Counts(int(tp[i]), int(fp[i]), int(fn[i]))
        for i, name in enumerate(network.attributes)
    }
    report.rewards = reward_counts
    return report
