"""How often an honest estimator passes the calibration's three tests over 16 seeds.

    python docs/calibration_odds.py

The calibration (``identification/calibration.py``) judges each value over 16
seeds by three tests: coverage of its 95 % interval at least 14/16, z's standard
deviation within 0.6-1.5, and the median interval half-width at most 3 RMS errors.
This simulates an estimator that is right by construction: errors N(0, σ²), and a
standard error from ν degrees of freedom (σ² χ²_ν / ν, a jackknife over ν + 1
windows; ν = inf: the standard error is exact), with the interval ±1.96 SE or
Student's ±t_ν SE. It prints, per ν and quantile, the probability that one value
fails each test, that it passes all three, and that twelve independent values all
pass (the campaign reports 18 values, of which m_b/J_b and m_h/J_h are one each
and the rest partly correlated).
"""

from __future__ import annotations

import argparse

import numpy as np
import scipy.stats

SEEDS = 16
VALUES = 12


def odds(dof: float, quantile: float, trials: int, rng: np.random.Generator
         ) -> dict[str, float]:
    """Probabilities of failing each test, of passing one value and of passing VALUES."""
    error = rng.normal(size=(trials, SEEDS))
    if np.isinf(dof):
        se = np.ones_like(error)
    else:
        se = np.sqrt(rng.chisquare(dof, size=error.shape) / dof)
    z = error / se
    coverage = (np.abs(z) <= quantile).sum(axis=1) >= 14
    spread = z.std(axis=1, ddof=1)
    z_ok = (spread >= 0.6) & (spread <= 1.5)
    width = np.median(quantile * se, axis=1) / np.sqrt((error**2).mean(axis=1)) <= 3.0
    one = float(np.mean(coverage & z_ok & width))
    return {"coverage fails": 1 - float(coverage.mean()), "z std fails": 1 - float(z_ok.mean()),
            "width fails": 1 - float(width.mean()), "one passes": one,
            f"{VALUES} pass": one**VALUES}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"| ν | quantile | coverage fails | z std fails | width fails | one passes "
          f"| {VALUES} pass |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for dof in (9.0, 11.0, 13.0, 19.0, float("inf")):
        quantiles = [1.96] if np.isinf(dof) else [1.96, float(scipy.stats.t.ppf(0.975, dof))]
        for quantile in quantiles:
            row = odds(dof, quantile, args.trials, rng)
            cells = " | ".join(f"{v:.2f}" for v in row.values())
            print(f"| {dof:g} | {quantile:.2f} | {cells} |")


if __name__ == "__main__":
    main()
