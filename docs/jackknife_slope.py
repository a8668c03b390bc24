"""Does a window jackknife cover when a few windows carry most of a value? A synthetic slope.

    python docs/jackknife_slope.py

Experiment 3's fit in miniature: F = c_c sign(v) + c_g v + white noise over ten windows
of 60 rows, five speeds each way, so that the two fastest windows carry most of c_g.
Over many runs it prints, for c_g: the windows' effective count 1 / Σ s_g² (s_g: window
g's share of c_g's variance, from the fit's influence rows), the degrees of freedom the
standard errors' own scatter shows (2 mean(SE²)² / var(SE²)), z's spread, and the
coverage of ±t at the windows less one (what the campaign uses) and at the effective count.
"""

from __future__ import annotations

import argparse

import numpy as np

from gantry_twin.identification.fit import least_squares, quantile_95
from gantry_twin.identification.uncertainty import jackknife_covariance

SPEEDS = (0.02, 0.05, 0.1, 0.2, 0.4)
"""Cruise speeds, m/s, each run both ways."""
ROWS = 60
C_C, C_G, NOISE = 15.0, 20.0, 0.05


def design() -> tuple[np.ndarray, np.ndarray]:
    """Speeds of every row, and its window."""
    speeds = np.repeat(np.array(SPEEDS), 2) * np.tile([1.0, -1.0], len(SPEEDS))
    return np.repeat(speeds, ROWS), np.repeat(np.arange(len(speeds)), ROWS)


def effective_windows(v: np.ndarray, groups: np.ndarray) -> float:
    """1 / Σ s_g², s_g the share of window g in Σ_i h_i² (h: c_g's influence row)."""
    a = np.column_stack([np.sign(v), v])
    influence = np.linalg.solve(a.T @ a, a.T)[1]
    shares = np.bincount(groups, influence**2)
    shares /= shares.sum()
    return float(1.0 / np.sum(shares**2))


def one_run(rng: np.random.Generator, v: np.ndarray, groups: np.ndarray
            ) -> tuple[float, float]:
    """(error of c_g, its delete-one-window jackknife standard error)."""
    force = C_C * np.sign(v) + C_G * v + NOISE * rng.normal(size=v.size)

    def c_g(keep: np.ndarray) -> float:
        return least_squares({"c_c": np.sign(v[keep]), "c_g": v[keep]}, force[keep])["c_g"]

    windows = int(groups.max()) + 1
    replicates = np.array([[c_g(groups != g)] for g in range(windows)])
    return c_g(np.ones(v.size, bool)) - C_G, float(np.sqrt(jackknife_covariance(replicates)[0, 0]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    v, groups = design()
    windows = int(groups.max()) + 1
    runs = np.array([one_run(rng, v, groups) for _ in range(args.runs)])
    z = runs[:, 0] / runs[:, 1]
    variance = runs[:, 1] ** 2
    count = effective_windows(v, groups)
    nu = (windows - 1) * count / windows
    print(f"windows {windows}, effective count {count:.2f} (nu {nu:.2f})")
    print(f"nu from the standard errors' scatter {2.0 / (variance.var() / variance.mean()**2):.2f}")
    print(f"z std {z.std():.3f}; coverage at t({windows - 1}) "
          f"{np.mean(np.abs(z) <= quantile_95(windows - 1.0)):.3f}, "
          f"at t({nu:.2f}) {np.mean(np.abs(z) <= quantile_95(nu)):.3f}")


if __name__ == "__main__":
    main()
