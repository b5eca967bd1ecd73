"""The simple GA: its operators' statistics, bounds, and determinism."""
import numpy as np
import pytest

from frictionga_ros.core.ga import SimpleGA, crossover, decode, roulette


def make(n=100, p_c=0.98, p_m=0.002, elitism=False, seed=0, bits=(12, 12), gens=50):
    return SimpleGA(n, gens, bits[0], bits[1], (0.0, 3.0, 0.0, 3.0), p_c, p_m, elitism,
                    np.random.default_rng(seed))


def test_roulette_frequencies_are_proportional_to_fitness():
    fitness = np.array([1.0, 2.0, 3.0, 4.0, 0.0])
    picks = roulette(fitness, np.random.default_rng(0).random(200_000))
    freq = np.bincount(picks, minlength=5) / len(picks)
    assert np.allclose(freq, fitness / fitness.sum(), atol=0.004)
    assert freq[4] == 0.0


def test_roulette_with_all_zero_fitness_is_uniform():
    picks = roulette(np.zeros(4), np.random.default_rng(1).random(100_000))
    assert np.allclose(np.bincount(picks) / 100_000, 0.25, atol=0.005)


def test_single_point_crossover_swaps_tails():
    zeros, ones = np.zeros((1, 10), np.uint8), np.ones((1, 10), np.uint8)
    parents = np.vstack([zeros, ones] * 3)
    children = crossover(parents, np.array([True, False, True]), np.array([3, 5, 9]))
    assert children[0].tolist() == [0, 0, 0] + [1] * 7
    assert children[1].tolist() == [1, 1, 1] + [0] * 7
    assert (children[2:4] == parents[2:4]).all()
    assert children[4].tolist() == [0] * 9 + [1]


def test_crossover_rate_and_sites_statistics():
    """Breed generations of alternating all-0/all-1 parents with equal fitness: a child that
    mixes 0s and 1s was crossed; the rate matches p_c among mixed-parent pairs."""
    ga = make(n=20000, p_c=0.7, p_m=0.0, bits=(6, 6))
    ga.pop[:] = 0
    ga.pop[1::2] = 1
    ga._breed(np.ones(ga.n), 0)
    pairs = ga.pop.reshape(-1, 2, 12)
    mixed = np.array([len(set(row.tolist())) > 1 for row in pairs[:, 0]])
    # a pair is crossable-visible only if its parents differed (probability 1/2)
    assert mixed.mean() == pytest.approx(0.7 * 0.5, abs=0.015)
    sites = [int(np.argmax(row != row[0])) for row in pairs[mixed, 0]]
    assert min(sites) >= 1 and max(sites) <= 11
    counts = np.bincount(sites, minlength=12)[1:]
    assert counts.min() > 0.8 * counts.mean()


def test_mutation_rate_statistics():
    ga = make(n=1000, p_c=0.0, p_m=0.05)
    ga.pop[:] = 0
    ga._breed(np.ones(ga.n), 0)
    assert ga.pop.mean() == pytest.approx(0.05, abs=0.005)


def test_no_crossover_no_mutation_copies_parents():
    ga = make(p_c=0.0, p_m=0.0)
    before = {row.tobytes() for row in ga.pop}
    ga._breed(np.random.default_rng(2).random(ga.n), 0)
    assert {row.tobytes() for row in ga.pop} <= before


def test_decode_bounds_and_resolution():
    assert decode(np.zeros(12), 0.0, 3.0) == 0.0
    assert decode(np.ones(12), 0.0, 3.0) == 3.0
    ga = make(n=500)
    for gen in range(5):
        assert (ga.mu >= 0.0).all() and (ga.mu <= 3.0).all()
        assert (ga.sigma >= 0.0).all() and (ga.sigma <= 3.0).all()
        ga.tell_generation(np.random.default_rng(gen).random(ga.n))


def test_ask_tell_protocol_and_best_per_generation():
    ga = make(n=4, gens=2)
    fit = [0.1, 0.9, 0.3, 0.2]
    asked = []
    for f in fit:
        asked.append(ga.ask())
        best = ga.tell(f)
    assert best.gen == 1 and (best.mu, best.sigma) == asked[1] and best.fitness == 0.9
    with pytest.raises(RuntimeError):
        ga.tell(0.5)
    for _ in range(4):
        ga.ask()
        best = ga.tell(0.5)
    assert ga.done and best.gen == 2
    with pytest.raises(RuntimeError):
        ga.ask()


def test_elitism_keeps_the_best():
    ga = make(elitism=True, p_m=0.5)
    fit = np.random.default_rng(4).random(ga.n)
    best_bits = ga.pop[int(np.argmax(fit))].copy()
    ga.tell_generation(fit)
    assert (ga.pop[0] == best_bits).all()


def test_same_seed_same_run_bit_for_bit():
    def history(seed):
        ga, rng = make(seed=seed), np.random.default_rng(99)
        while not ga.done:
            mu, sigma = ga.ask()
            ga.tell(float(np.exp(-abs(mu - 0.5) - abs(sigma - 2.0)) + 1e-3 * rng.random()))
        return [b.as_dict() for b in ga.history]
    assert history(7) == history(7)
    assert history(7) != history(8)
