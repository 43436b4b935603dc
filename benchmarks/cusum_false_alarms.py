"""False alarms of the plus tree's F/T scan guard on noise alone, per scan line.

The plus tree's probes (``ProbeLine``) tare the lateral force with the mean of
``rest_samples`` readings at rest, joined by the scan's own readings once they are
``scan_tare_lag`` ticks old (``force_watch.ScanTare``), and watch the push against
the move with a one-sided CUSUM (``force_watch.PushCusum``: fixed ``push_drift``, alarm at
``push_sigmas`` rest spreads, spike at ``spike_sigmas``). This script feeds that
guard, with ``ProbeLineParams``' defaults, white noise of each standard deviation
for as many ticks as one scan line takes at the speed ``force_watch.paced_speed``
gives for that noise, and counts the lines that alarm with nothing there. The tare
is the mean of its own noisy readings, so its error is part of the result.

    python benchmarks/cusum_false_alarms.py                      # 1.2 and 3.6 N
    python benchmarks/cusum_false_alarms.py --sigma 1.2 2.4 3.6 5 --rest 12 48 --lag 0 50

It measures the guard alone: no drift, filter, inertia or contact, so it is a lower
bound on the false contacts of the simulated rig at the same noise.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from behaviours.force_watch import RestNoise, ScanTare, paced_speed
from behaviours.probe_shape import ProbeLineParams


def false_alarm_rate(
    sigma: float, rest: int, lag: int, ticks: int, trials: int, rng: np.random.Generator
) -> float:
    """The fraction of ``trials`` scans of ``ticks`` readings of noise ``sigma`` that alarm,
    with ``rest`` rest readings and the scan's readings joining the tare after ``lag``."""
    p = ProbeLineParams()
    alarms = 0
    for _ in range(trials):
        at_rest = RestNoise()
        for fx, fy in rng.normal(0.0, sigma, (rest, 2)):
            at_rest.add(fx, fy)
        tare = ScanTare(at_rest, lag)
        guard = p.scan_guard(sigma)
        for fx, fy in rng.normal(0.0, sigma, (ticks, 2)):
            f = tare.tared(fx, fy)
            if guard.update(float(f[1]), math.hypot(f[0], f[1])):
                alarms += 1
                break
    return alarms / trials


def main(argv: list[str] | None = None) -> int:
    """Print the false-alarm rate per scan line for each noise and rest-sample count."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigma", type=float, nargs="+", default=[1.2, 3.6], help="noise (N)")
    ap.add_argument("--rest", type=int, nargs="+", default=[12], help="rest readings")
    ap.add_argument(
        "--lag",
        type=int,
        nargs="+",
        default=[ProbeLineParams().scan_tare_lag],
        help="ticks before a scan reading joins the tare (0: the rest readings alone)",
    )
    ap.add_argument("--line", type=float, default=0.25, help="scan line length (m)")
    ap.add_argument("--rate", type=float, default=50.0, help="tick rate (Hz)")
    ap.add_argument("--speed", type=float, default=0.08, help="the tree's scan speed (m/s)")
    ap.add_argument("--trials", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    p = ProbeLineParams()
    rng = np.random.default_rng(args.seed)
    print(
        "| noise (N) | rest readings | tare lag (ticks) | scan speed (m/s) | ticks per line "
        "| false alarms per line |"
    )
    print("|---|---|---|---|---|---|")
    for sigma in args.sigma:
        speed = paced_speed(args.speed, sigma, p.slow_noise, p.min_scan_speed)
        ticks = max(1, round(args.line / speed * args.rate))
        for rest in args.rest:
            for lag in args.lag:
                rate = false_alarm_rate(sigma, rest, lag, ticks, args.trials, rng)
                print(
                    f"| {sigma:g} | {rest} | {lag} | {speed:.3f} | {ticks} | {100 * rate:.1f} % |"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
