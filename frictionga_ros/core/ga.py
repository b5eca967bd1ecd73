"""A simple genetic algorithm (Goldberg 1989, the paper's ref. 14), driven one individual at a time.

Binary strings of N_mu + N_sigma bits code (mu_e, sigma_e) on the box Omega (section 3.2).
Each generation: fitness-proportional (roulette) reproduction of N parents (or, for the
learners beside the paper's, tournaments of two), mating of
consecutive pairs with single-point crossover at probability p_c, bitwise mutation at
probability p_m; optionally the best individual is carried over unchanged (elitism).

The learner asks for one individual per sample and tells its fitness one sample later, so
the interface is :meth:`SimpleGA.ask` / :meth:`SimpleGA.tell`. All random numbers come from
one numpy Generator and are drawn only when a generation is bred, in a fixed order, so the
same seed gives the same run bit for bit however the evaluations are scheduled.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Best:
    """The best-fit individual of one generation (gen counts from 1); a learner that states
    its estimate's uncertainty (core/uncertainty.py) gives the standard errors se_mu, se_sigma
    of mu and sigma (nan: none stated)."""
    gen: int
    mu: float
    sigma: float
    fitness: float
    se_mu: float = float("nan")
    se_sigma: float = float("nan")

    def as_dict(self) -> dict:
        out = {"gen": self.gen, "mu": self.mu, "sigma": self.sigma, "fitness": self.fitness}
        if self.se_mu == self.se_mu or self.se_sigma == self.se_sigma:  # either stated
            out["se_mu"], out["se_sigma"] = self.se_mu, self.se_sigma
        return out


def decode(bits: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Value of each row of ``bits`` (most significant bit first) on [lo, hi]."""
    n = bits.shape[-1]
    weights = 2.0 ** np.arange(n - 1, -1, -1)
    return lo + (hi - lo) * (bits @ weights) / (2.0 ** n - 1.0)


def roulette(fitness: np.ndarray, draws: np.ndarray) -> np.ndarray:
    """Indices picked with probability proportional to fitness, one per uniform draw in [0, 1)."""
    total = fitness.sum()
    if not total > 0.0:  # all zero: every individual equally likely
        return np.minimum((draws * len(fitness)).astype(np.int64), len(fitness) - 1)
    cdf = np.cumsum(fitness) / total
    return np.minimum(np.searchsorted(cdf, draws, side="right"), len(fitness) - 1)


def tournament(fitness: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Indices of the fitter of each pair of drawn indices (a tournament of two; ties: the
    first)."""
    a, b = pairs[:, 0], pairs[:, 1]
    return np.where(fitness[a] >= fitness[b], a, b)


def crossover(parents: np.ndarray, do: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Single-point crossover of rows (0,1), (2,3), ...; pair i swaps tails from points[i] on
    where do[i]. An odd last row passes unchanged."""
    children = parents.copy()
    n_bits = parents.shape[1]
    tail = np.arange(n_bits)[None, :] >= points[:, None]  # (pairs, bits)
    swap = tail & do[:, None]
    a, b = parents[0:2 * len(do):2], parents[1:2 * len(do):2]
    children[0:2 * len(do):2] = np.where(swap, b, a)
    children[1:2 * len(do):2] = np.where(swap, a, b)
    return children


class SimpleGA:
    """The paper's GA over (mu_e, sigma_e), see the module docstring."""

    def __init__(self, population: int, generations: int, bits_mu: int, bits_sigma: int,
                 box: tuple[float, float, float, float], crossover_probability: float,
                 mutation_probability: float, elitism: bool, rng: np.random.Generator,
                 selection: str = "roulette"):
        self.n, self.generations = int(population), int(generations)
        self.bits_mu, self.bits_sigma = int(bits_mu), int(bits_sigma)
        self.box = tuple(float(b) for b in box)
        self.p_c, self.p_m, self.elitism = float(crossover_probability), \
            float(mutation_probability), bool(elitism)
        self.rng = rng
        if selection not in ("roulette", "tournament"):
            raise ValueError(f"unknown selection {selection!r}")
        self.selection = selection
        self.pop = rng.integers(0, 2, (self.n, self.bits_mu + self.bits_sigma), dtype=np.uint8)
        self._decode()
        self.fitness = np.zeros(self.n)
        self.i = 0  # next individual to ask for
        self.told = 0
        self.gen = 1
        self.history: list[Best] = []

    @classmethod
    def from_params(cls, p, rng: np.random.Generator) -> "SimpleGA":
        return cls(p.population, p.generations, p.bits_mu, p.bits_sigma,
                   (p.mu_min, p.mu_max, p.sigma_min, p.sigma_max), p.crossover_probability,
                   p.mutation_probability, p.elitism, rng)

    def _decode(self) -> None:
        lo_mu, hi_mu, lo_s, hi_s = self.box
        self.mu = decode(self.pop[:, :self.bits_mu], lo_mu, hi_mu)
        self.sigma = decode(self.pop[:, self.bits_mu:], lo_s, hi_s)

    @property
    def done(self) -> bool:
        """All generations have been evaluated."""
        return len(self.history) >= self.generations

    @property
    def best(self) -> Best | None:
        """The best-fit individual of the latest completed generation."""
        return self.history[-1] if self.history else None

    def ask(self) -> tuple[float, float]:
        """The next individual to try, (mu_e, sigma_e)."""
        if self.done:
            raise RuntimeError("the GA has run all its generations")
        if self.i >= self.n:
            raise RuntimeError("ask() called again before tell() for the last individual")
        mu, sigma = float(self.mu[self.i]), float(self.sigma[self.i])
        self.i += 1
        return mu, sigma

    def unask(self) -> None:
        """The individual asked for last was never tried (its sample was lost): ask() gives
        it again."""
        if self.i <= self.told:
            raise RuntimeError("unask() without a pending ask()")
        self.i -= 1

    def tell(self, fitness: float) -> Best | None:
        """The fitness of the individual asked for last; returns the generation's best once
        the generation is complete (and breeds the next), else None."""
        if self.told >= self.i:
            raise RuntimeError("tell() without a pending ask()")
        self.fitness[self.told] = fitness
        self.told += 1
        if self.told < self.n:
            return None
        return self.tell_generation(self.fitness)

    def tell_generation(self, fitness: np.ndarray) -> Best:
        """Fitness of the whole current generation at once (the batch engine's path)."""
        fitness = np.asarray(fitness, dtype=np.float64)
        j = int(np.argmax(fitness))
        best = Best(self.gen, float(self.mu[j]), float(self.sigma[j]), float(fitness[j]))
        self.history.append(best)
        if not self.done:
            self._breed(fitness, j)
            self.gen += 1
        self.i = self.told = 0
        return best

    def _breed(self, fitness: np.ndarray, j_best: int) -> None:
        n, n_bits, rng = self.n, self.pop.shape[1], self.rng
        if self.selection == "roulette":
            parents = self.pop[roulette(fitness, rng.random(n))]
        else:
            parents = self.pop[tournament(fitness, rng.integers(0, n, (n, 2)))]
        pairs = n // 2
        do = rng.random(pairs) < self.p_c
        points = rng.integers(1, n_bits, pairs) if n_bits > 1 else np.ones(pairs, dtype=np.int64)
        children = crossover(parents, do, points)
        flip = rng.random(children.shape) < self.p_m
        children ^= flip.astype(np.uint8)
        if self.elitism:
            children[0] = self.pop[j_best]
        self.pop = children
        self._decode()
