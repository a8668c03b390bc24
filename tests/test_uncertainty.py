"""Uncertainty estimators on synthetic data with known values: the window jackknife's
coverage under correlated noise, propagation through the ledger, the spectral test's
level and power, eq. (21)'s bias from the true bodies, the steady-state fits' taper and
the maps' cell means."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from gantry_twin.controllers import DEFAULT_CONTROL_RATE_HZ
from gantry_twin.identification import least_squares
from gantry_twin.identification.bias import eq21_errors
from gantry_twin.identification.fit import Estimate, quantile_95
from gantry_twin.identification.maps import MAP_SPEED_M_S, cell_means
from gantry_twin.identification.spectral import LEVEL, harmonic_p_value, strongest_peak
from gantry_twin.identification.uncertainty import Ledger, jackknife_covariance, sensitivities
from gantry_twin.identification.windows import lomb_scargle, ringing_frequency, taper
from gantry_twin.models import TABLE_I
from gantry_twin.models.phenomena import Encoder

WINDOWS, LENGTH, MASS = 12, 100, 20.0


def _noise(rng: np.random.Generator, kind: str, n: int) -> np.ndarray:
    """MA(1) with θ = -0.9 (differenced counts: sums telescope) or AR(1) with φ = 0.8."""
    e = rng.normal(0.0, 1.0, n + 1)
    if kind == "ma":
        return e[1:] - 0.9 * e[:-1]
    out = np.empty(n)
    out[0] = e[0] / math.sqrt(1 - 0.64)
    for k in range(1, n):
        out[k] = 0.8 * out[k - 1] + e[k]
    return out


def _experiment(rng: np.random.Generator, kind: str) -> tuple[float, float, float]:
    """An IV fit of a mass over WINDOWS windows of piecewise-constant instrument, noise in
    each window independent of the others: (estimate, jackknife SE, i.i.d. SE)."""
    instrument = np.repeat(rng.choice([-1.0, 1.0], WINDOWS) * rng.uniform(2.0, 8.0, WINDOWS),
                           LENGTH)
    groups = np.repeat(np.arange(WINDOWS), LENGTH)
    accel = instrument + 0.05 * rng.normal(size=instrument.size)
    force = MASS * accel + 3.0 + np.concatenate([_noise(rng, kind, LENGTH)
                                                 for _ in range(WINDOWS)])

    def fit(keep: np.ndarray) -> tuple[float, float]:
        result = least_squares({"m": accel[keep], "offset": np.ones(keep.sum())}, force[keep],
                               instruments={"m": instrument[keep]})
        return result["m"], float(result.std_errors[0])

    value, iid = fit(np.ones(groups.size, bool))
    replicates = np.array([[fit(groups != g)[0]] for g in range(WINDOWS)])
    return value, math.sqrt(jackknife_covariance(replicates)[0, 0]), iid


@pytest.mark.parametrize("kind", ["ma", "ar"])
def test_window_jackknife_covers_under_correlated_noise(kind: str) -> None:
    rng = np.random.default_rng(7)
    runs = np.array([_experiment(rng, kind) for _ in range(300)])
    z = (runs[:, 0] - MASS) / runs[:, 1]
    coverage = np.mean(np.abs(z) <= 1.96)
    assert 0.9 <= coverage <= 0.99, coverage
    # Over 12 windows z is t-like with about 10 degrees of freedom: std sqrt(10/8) = 1.12.
    assert 0.85 <= np.std(z) <= 1.3
    spread = np.std(runs[:, 0])
    assert np.median(runs[:, 1]) == pytest.approx(spread, rel=0.2)
    if kind == "ma":  # the i.i.d. formula overstates a telescoping noise's error several times
        assert np.median(runs[:, 2]) > 3.0 * spread
    else:  # and understates a positively correlated one
        assert np.median(runs[:, 2]) < 0.5 * spread


def test_jackknife_refuses_one_group() -> None:
    with pytest.raises(ValueError, match="two groups"):
        jackknife_covariance(np.zeros((1, 2)))


def test_ledger_carries_earlier_uncertainty_into_later_values() -> None:
    """k from a first experiment, then y = 2 + 3 k - data: SE(y) and Cov(y, k) come through,
    and a derived ratio matches Monte Carlo."""
    ledger = Ledger()
    ledger.add({"k": 1.5}, np.array([[4e-4]]), {})
    ledger.add({"y": 6.5}, np.array([[1e-4]]), {"y": {"k": 3.0}})
    assert ledger.std_error("y") == pytest.approx(math.sqrt(1e-4 + 9 * 4e-4))
    np.testing.assert_allclose(ledger.covariance(["k", "y"]),
                               [[4e-4, 1.2e-3], [1.2e-3, 3.7e-3]])
    ledger.derive("r", lambda y, k: y / k, ("y", "k"))
    rng = np.random.default_rng(1)
    k = 1.5 + 0.02 * rng.normal(size=200_000)
    y = 6.5 + 3.0 * (k - 1.5) + 0.01 * rng.normal(size=k.size)
    assert ledger.std_error("r") == pytest.approx(np.std(y / k), rel=0.05)


def test_sensitivities_are_the_derivatives_of_a_fit() -> None:
    def evaluate(known: dict[str, float]) -> dict[str, float]:
        return {"a": 2.0 * known["k"] - known["j"], "b": 5.0}

    known = {"k": 3.0, "j": 1.0}
    out = sensitivities(evaluate, known, evaluate(known))
    assert out["a"] == pytest.approx({"k": 2.0, "j": -1.0})
    assert out["b"] == {}


def _grid_noise(rng: np.random.Generator, n: int, coloured: bool) -> np.ndarray:
    """White, or AR(1) with φ = 0.7 (a smooth spectrum falling 30 times to the band's end)."""
    white = rng.normal(0.0, 0.05, n)
    return scipy.signal.lfilter([1.0], [1.0, -0.7], white) if coloured else white


@pytest.mark.parametrize("coloured", [False, True])
def test_spectral_test_rejects_noise_at_its_level(coloured: bool) -> None:
    rng = np.random.default_rng(11)
    p = np.array([strongest_peak(_grid_noise(rng, 3600, coloured), 1e-4, 4e-4, 0.18).p_value
                  for _ in range(300)])
    assert np.mean(p < LEVEL) <= 0.01
    assert np.mean(p < 0.1) <= 0.2  # the test's level holds away from the tail, too


def test_spectral_test_keeps_a_true_harmonic_and_finds_its_period() -> None:
    rng = np.random.default_rng(12)
    q = np.arange(3600) * 1e-4
    kept = []
    for _ in range(50):
        signal = 0.05 * np.sin(2 * math.pi * q / 0.024 + 1.0) + _grid_noise(rng, q.size, False)
        peak = strongest_peak(signal, 1e-4, 4e-4, 0.18)
        kept.append(peak.significant)
        assert peak.period == pytest.approx(0.024, rel=5e-3)
    assert all(kept)  # an amplitude equal to the noise's rms, over 15 periods
    second = 0.05 * np.sin(2 * math.pi * q / 0.012) + _grid_noise(rng, q.size, False)
    assert harmonic_p_value(second, 1e-4, 0.012) < LEVEL
    assert harmonic_p_value(_grid_noise(rng, q.size, False), 1e-4, 0.012) > LEVEL


def test_eq21_alone_gives_table_i_its_bar_errors() -> None:
    """With every measured quantity perfect, eq. (21) alone: m_b +0.065 %, J_b -0.067 %,
    m_1 -0.072 % (measured on the twin), J_h +5.2 % (Table I's J_h is 0.05, the bar 0.0526)."""
    errors = eq21_errors(TABLE_I)
    assert errors["m_b"] == pytest.approx(0.00065, abs=2e-5)
    assert errors["J_b"] == pytest.approx(-0.00067, abs=2e-5)
    assert errors["m_1"] == pytest.approx(-0.00072, abs=2e-5)
    assert errors["J_h"] == pytest.approx(0.0521, abs=1e-3)


def test_taper_vanishes_at_each_windows_edges_and_splits_at_gaps() -> None:
    index = np.concatenate([np.arange(10, 19), np.arange(40, 45)])
    weights = taper(index)
    assert weights.shape == index.shape
    np.testing.assert_allclose(weights[:9], weights[:9][::-1], atol=1e-15)  # symmetric
    assert weights[4] == pytest.approx(1.0) and weights[11] == pytest.approx(1.0)
    for edge in (0, 8, 9, 13):
        assert weights[edge] < 0.3


def test_a_tapered_fit_averages_out_the_d_terms_edge_leak() -> None:
    """Cruise windows at ten speeds whose force carries a D term on white reading noise,
    k (e_k - e_(k-1)): over a window it sums to the two edge readings' difference, which a
    uniform fit keeps and the taper spreads; the tapered c_c and c_g spread
    0.6 times as much over draws or less, and both are exact without noise."""
    rng = np.random.default_rng(3)
    speeds = np.array([-0.4, -0.2, -0.1, -0.05, -0.02, 0.02, 0.05, 0.1, 0.2, 0.4])
    length, gap = 60, 20
    index = np.concatenate([np.arange(w * (length + gap), w * (length + gap) + length)
                            for w in range(len(speeds))])
    v = np.repeat(speeds, length)

    def fits(noise: float) -> np.ndarray:
        e = rng.normal(0.0, noise, len(v) + 1)
        force = 11.6 * np.sign(v) + 10.0 * v + 2000.0 * np.diff(e)
        out = []
        for weights in (None, taper(index)):
            fit = least_squares({"c_c": np.sign(v), "c_g": v}, force, weights=weights)
            out.append([fit["c_c"], fit["c_g"]])
        return np.array(out)

    np.testing.assert_allclose(fits(0.0)[1], [11.6, 10.0], rtol=1e-12)
    draws = np.array([fits(1e-6) for _ in range(200)])
    uniform, tapered = draws[:, 0].std(axis=0), draws[:, 1].std(axis=0)
    assert np.all(tapered < 0.6 * uniform), (tapered, uniform)  # 0.40 in theory at n = 60


def test_weights_are_checked() -> None:
    x = np.linspace(1.0, 2.0, 20)
    with pytest.raises(ValueError, match="weights"):
        least_squares({"a": x}, x, weights=-np.ones(20))
    with pytest.raises(ValueError, match="weights"):
        least_squares({"a": x}, x, weights=np.ones(19))


def test_cell_means_average_every_sample_of_a_cell() -> None:
    """A traverse's samples at known positions: each cell's value is the mean of all the
    samples in it (noise down by the square root of their count), an unreached cell is
    interpolated from its neighbours."""
    rng = np.random.default_rng(5)
    grid = np.arange(0.0, 0.01, 1e-4)
    q = np.linspace(-0.5e-4, 0.01, 2500)
    q = q[(q < 0.0048) | (q > 0.0052)]  # cells 49-51 unreached, 48 and 52 half
    f = np.sin(2 * np.pi * q / 0.004) + rng.normal(0.0, 0.1, len(q))
    means = cell_means(grid, 1e-4, q, f)
    cell = np.floor(q / 1e-4 + 0.5).astype(int)
    for k in (0, 10, 47, 99):
        assert means[k] == pytest.approx(f[cell == k].mean(), rel=1e-12)
    assert means[50] == pytest.approx(0.5 * (means[48] + means[52]), rel=1e-12)
    reached = np.isin(np.arange(len(grid)), cell)
    assert reached.sum() == len(grid) - 3
    error = (means - np.sin(2 * np.pi * grid / 0.004))[reached]
    assert np.std(error) < 1.3 * 0.1 / math.sqrt(25)  # 25 samples a cell


def test_ledger_gives_welch_satterthwaite_degrees_of_freedom() -> None:
    """Two experiments' values of variances 4 and 1 (9 and 4 degrees of freedom) and their
    sum: the sum's degrees of freedom are (4 + 1)² / (4²/9 + 1²/4); a value carried into a
    later experiment with no noise of its own keeps its source's."""
    ledger = Ledger()
    ledger.add({"a": 1.0}, np.array([[4.0]]), {}, ("one", 9.0))
    ledger.add({"b": 2.0}, np.array([[1.0]]), {}, ("two", 4.0))
    ledger.add({"c": 6.0}, np.zeros((1, 1)), {"c": {"a": 3.0}})
    ledger.derive("a+b", lambda a, b: a + b, ("a", "b"))
    assert ledger.dof("a") == 9.0 and ledger.dof("c") == pytest.approx(9.0)
    assert ledger.dof("a+b") == pytest.approx(25.0 / (16.0 / 9.0 + 1.0 / 4.0), rel=1e-5)
    assert ledger.std_error("a+b") == pytest.approx(math.sqrt(5.0), rel=1e-5)
    with pytest.raises(ValueError, match="source 'one'"):
        ledger.add({"d": 0.0}, np.ones((1, 1)), {}, ("one", 3.0))


def test_intervals_use_students_t_at_their_degrees_of_freedom() -> None:
    assert quantile_95(math.inf) == 1.96
    assert quantile_95(9.0) == pytest.approx(2.262, abs=1e-3)  # 10 windows
    lo, hi = Estimate(10.0, 1.0, "test", bias_bound=0.5, dof=9.0).interval_95
    assert (lo, hi) == pytest.approx((10.0 - 2.7622, 10.0 + 2.7622), abs=1e-4)
    with pytest.raises(ValueError, match="degrees of freedom"):
        quantile_95(0.0)


def test_the_traverse_advances_half_a_count_more_than_whole_counts_a_tick() -> None:
    """At a whole number of counts a tick the readings' quantisation error drifts into a
    slow pattern locked to position that reads as a map; at n + 1/2 it alternates from
    tick to tick and each cell's mean (about 25 ticks) averages it out."""
    counts = MAP_SPEED_M_S / DEFAULT_CONTROL_RATE_HZ / Encoder().resolution
    assert counts % 1.0 == pytest.approx(0.5, abs=1e-9)
    assert 20 <= 1e-4 / (MAP_SPEED_M_S / DEFAULT_CONTROL_RATE_HZ) <= 30  # ticks a cell


def test_the_fast_lomb_scargle_is_scipys_and_finds_a_ringing_mode() -> None:
    """Windows of a 10 kHz record with gaps, a 47.3 Hz mode in noise: the chirp-z sums
    give scipy's periodogram, and the ringing frequency is the mode's."""
    rng = np.random.default_rng(4)
    time = np.arange(20_000) * 1e-4
    time = time[np.sin(3.0 * time) > -0.2]  # gaps between windows
    values = rng.normal(size=len(time)) + 0.3 * np.sin(2.0 * math.pi * 47.3 * time)
    frequency = np.linspace(10.0, 150.0, 400)
    fast = lomb_scargle(time, values - values.mean(), frequency)
    exact = scipy.signal.lombscargle(time, values - values.mean(), 2.0 * math.pi * frequency)
    assert np.max(np.abs(fast - exact)) < 1e-7 * np.max(exact)
    assert ringing_frequency(time, values) == pytest.approx(47.3, abs=0.1)
    jittered = time + rng.uniform(0.0, 1e-5, len(time))  # off the grid: scipy's own
    assert np.array_equal(lomb_scargle(jittered, values, frequency),
                          scipy.signal.lombscargle(jittered, values, 2.0 * math.pi * frequency))
