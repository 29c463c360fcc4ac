"""Helpers shared by the plant tests (not a test module)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from hil.plant import Plant, PlantParams, load_plant_params
from hil.plant.params import draw_truth

from hil.tests._rig_helpers import FULL
OFF = np.zeros(5, dtype=np.uint8)


def params(seed: int = 1, path: Path = FULL, scale: float = 1.0, **plant_overrides: object) -> PlantParams:
    p = load_plant_params(path, seed=seed, mismatch_scale=scale)
    if plant_overrides:
        section = dataclasses.replace(p.plant, **plant_overrides)
        p = dataclasses.replace(p, plant=section, truth=draw_truth(p.told, section, seed))
    return p


def plant(seed: int = 1, **kw: object) -> Plant:
    return Plant(params(seed, **kw))


def run(pl: Plant, duty: list[int] | np.ndarray, direction: list[int] | np.ndarray, ticks: int) -> None:
    d, r = np.asarray(duty, dtype=np.uint8), np.asarray(direction, dtype=np.uint8)
    for _ in range(ticks):
        pl.advance(d, r)
