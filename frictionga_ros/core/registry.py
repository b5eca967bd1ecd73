"""Which learner and which plant a parameter set names: the registries of ``learner`` and
``engine`` (the one place that imports every implementation; the implementations import only
their base modules).
"""
from __future__ import annotations

import numpy as np

from .adaptive import Adaptive
from .delayed_ga import DelayedGA
from .learner import FrictionLearner, PaperGA
from .mujoco_plant import MujocoPlant
from .observer import ResidualObserver
from .plant import Plant
from .regression import RLS, ExtendedRLS, RegressionGA

#: ``learner`` value -> the learner's class (and how it is made from (p, rng))
LEARNERS = {
    "ga": lambda p, rng: PaperGA(p, rng),
    "rls": lambda p, rng: RLS(p),
    "ga_regression": lambda p, rng: RegressionGA(p, rng),
    "adaptive": lambda p, rng: Adaptive(p),
    "rls_extended": lambda p, rng: ExtendedRLS(p),
    "dob": lambda p, rng: ResidualObserver(p, static=False),
    "rls_dob": lambda p, rng: ResidualObserver(p, static=True),
    "ga_delayed": lambda p, rng: DelayedGA(p, rng),
}

#: ``engine`` value -> the plant's class
PLANTS = {"native": Plant, "mujoco": MujocoPlant}


def make_learner(p, rng: np.random.Generator | None = None) -> FrictionLearner:
    """The learner the parameter ``learner`` names."""
    try:
        make = LEARNERS[p.learner]
    except KeyError:
        raise ValueError(f"unknown learner {p.learner!r}") from None
    return make(p, rng)


def make_plant(p, free: bool = False):
    """The plant of ``p.engine``: plant.Plant (native) or mujoco_plant.MujocoPlant; ``free``:
    its commands' arrivals given by the caller (plant.Commanded)."""
    return PLANTS[getattr(p, "engine", "native")](p, free=free)
