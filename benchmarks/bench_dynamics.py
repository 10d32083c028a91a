"""Speed of the inverse dynamics: virtual-work recursion and Newton-Euler, by batch size.

    python benchmarks/bench_dynamics.py

Prints one table: time per sample and samples per second for batches of 1, 1e3, 1e4 and 1e5
samples, plus the single-sample float path that the FMU calls once per step. Targets (2-core
machine): >= 1,000,000 samples/s for batches of 1e4 and more; < 50 us for one sample.
"""

from __future__ import annotations

import time

import numpy as np

from pupu3_model import InverseDynamicsModel, RobotParameters, inverse_dynamics, newton_euler, straight_move


def best_time(function, repeats: int) -> float:
    """Best of five rounds of ``repeats`` calls, seconds per call."""
    rounds = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            function()
        rounds.append((time.perf_counter() - start) / repeats)
    return min(rounds)


def main() -> None:
    params = RobotParameters()
    moves = {}
    for n in (1, 1_000, 10_000, 100_000):
        move = straight_move((0.0, 0.0, 0.35), (0.05, 0.05, 0.2), 3.0, dt=3.0 / max(n - 1, 1), kind="quintic")
        if n == 1:
            move = type(move)(move.time[:1], move.position[:1], move.velocity[:1], move.acceleration[:1])
        moves[n] = move
    rows = []
    # the recursion first: Newton-Euler's large temporaries would leave the allocator cold
    for n, move in moves.items():
        seconds = best_time(lambda move=move: inverse_dynamics(params, move), max(2, 100_000 // n))
        rows.append(("virtual work (inverse_dynamics)", n, seconds))
    for n, move in moves.items():
        if n <= 10_000:
            seconds = best_time(lambda move=move: newton_euler(params, move), max(1, 2_000 // n))
            rows.append(("Newton-Euler 78x78", n, seconds))
    model = InverseDynamicsModel(params)
    sample = ((0.01, 0.02, 0.3), (0.1, -0.05, 0.2), (1.0, 0.5, -2.0))
    seconds = best_time(lambda: model.evaluate(*sample), 20_000)
    rows.append(("single sample (InverseDynamicsModel.evaluate)", 1, seconds))

    print(f"{'method':<48} {'batch':>8} {'us/sample':>11} {'samples/s':>13}")
    for method, n, seconds in rows:
        print(f"{method:<48} {n:>8} {seconds / n * 1e6:>11.3f} {n / seconds:>13,.0f}")
    print(f"numpy {np.__version__}; targets: >= 1,000,000 samples/s at 1e4+, single sample < 50 us")


if __name__ == "__main__":
    main()
