#!/usr/bin/env python3
"""The simulated agents of docs/model.md section 5 in batched numpy: the yardstick of shoal's engine.

Two uses:

  python3 benches/numpy_engine.py bench [--genomes 128] [--frames 2000] [--repeats 3]
      Times B genomes x 5 agents x (frames - 1) steps, every genome a lane of one batch, in
      float32, and prints `numpy_agent_steps_per_second=...` (the median of the repeats). Compare
      with the `agent_steps_per_second` of `shoal --jobs 1 bench` (engine and metrics) on the same
      machine; the README's Performance section gives the ratio.

  python3 benches/numpy_engine.py trajectory GENOME.json INIT.json FRAMES
      Prints the f64 trajectory from a given initial state as canonical CSV (frame,agent,x,y), an
      implementation independent of shoal's, that tests/integration/sim_reference.rs compares with
      `shoal simulate --init` (f64 engine).

Only numpy. The inputs, their order (neighbours by increasing distance, ties by index), the
controller and the motion rule follow docs/model.md section 5 literally, without shoal's shortcuts.
"""
import json
import statistics
import sys
import time

import numpy as np


def wrap(a):
    """Angle into (-pi, pi]."""
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w <= -np.pi, w + 2.0 * np.pi, w)


class Engine:
    """B independent groups of N agents, each group driven by its own genome."""

    def __init__(self, genomes, n, hidden, arena=(1.0, 1.0), fps=15.0, v_max=0.4, dv_max=0.04,
                 omega_max=6.0, domega_max=1.5, dtype=np.float32):
        self.t = dtype
        g = np.asarray(genomes, dtype=dtype)
        b, inputs = g.shape[0], 4 * n
        k = hidden
        o = 0
        self.w1 = g[:, o:o + k * inputs].reshape(b, k, inputs); o += k * inputs
        self.b1 = g[:, o:o + k]; o += k
        self.w2 = g[:, o:o + 2 * k].reshape(b, 2, k); o += 2 * k
        self.b2 = g[:, o:o + 2]; o += 2
        assert o == g.shape[1], f"genome of {g.shape[1]} numbers, expected {o}"
        self.n, self.b = n, b
        self.w, self.h = (dtype(v) for v in arena)
        self.diag = dtype(np.hypot(*arena))
        self.half = dtype(min(arena) / 2.0)
        self.dt = dtype(1.0 / fps)
        self.v_max, self.dv_max = dtype(v_max), dtype(dv_max)
        self.omega_max, self.domega_max = dtype(omega_max), dtype(domega_max)
        # The other agents of each focal agent, by index (N x (N-1)).
        self.others = np.array([[j for j in range(n) if j != i] for i in range(n)])

    def inputs(self, x, y, theta, v, omega):
        """The 4N inputs of every agent of every group: B x N x 4N."""
        n, t = self.n, self.t
        ox, oy = x[:, self.others], y[:, self.others]                     # B x N x N-1
        dx, dy = ox - x[:, :, None], oy - y[:, :, None]
        dist = np.hypot(dx, dy)
        # Neighbours by increasing distance, ties by index (a stable sort keeps index order).
        order = np.argsort(dist, axis=2, kind="stable")
        take = lambda a: np.take_along_axis(a, order, axis=2)
        dist, dx, dy = take(dist), take(dx), take(dy)
        ot, ov = take(theta[:, self.others]), take(v[:, self.others])
        th = theta[:, :, None]
        bearing = wrap(np.arctan2(dy, dx) - th)
        align = wrap(ot - th)
        dv = ov - v[:, :, None]
        walls = np.stack([x, self.w - x, y, self.h - y], axis=2)           # left right bottom top
        alphas = np.array([np.pi, 0.0, -np.pi / 2, np.pi / 2], dtype=t)
        nearest = np.argmin(walls, axis=2)                                  # first on ties
        wall_d = np.take_along_axis(walls, nearest[:, :, None], axis=2)[:, :, 0]
        wall_a = wrap(alphas[nearest] - theta)
        pi = t(np.pi)
        return np.concatenate([
            (v / self.v_max)[:, :, None], (omega / self.omega_max)[:, :, None],
            dist / self.diag, bearing / pi, align / pi, dv / self.v_max,
            (wall_d / self.half)[:, :, None], (wall_a / pi)[:, :, None],
        ], axis=2).astype(t)

    def step(self, x, y, theta, v, omega):
        inp = self.inputs(x, y, theta, v, omega)                            # B x N x I
        h = np.tanh(np.einsum("bki,bni->bnk", self.w1, inp) + self.b1[:, None, :])
        out = np.tanh(np.einsum("bok,bnk->bno", self.w2, h) + self.b2[:, None, :])
        v = np.clip(v + out[:, :, 0] * self.dv_max, 0, self.v_max)
        omega = np.clip(omega + out[:, :, 1] * self.domega_max, -self.omega_max, self.omega_max)
        theta = wrap(theta + omega * self.dt)
        x = np.clip(x + v * self.dt * np.cos(theta), 0, self.w)
        y = np.clip(y + v * self.dt * np.sin(theta), 0, self.h)
        return x, y, theta.astype(self.t), v, omega


def bench(genomes=128, frames=2000, repeats=3, n=5, hidden=10):
    rng = np.random.default_rng(0)
    g = rng.uniform(-1, 1, size=(genomes, hidden * 4 * n + hidden + 2 * hidden + 2))
    e = Engine(g, n, hidden)
    rates = []
    for _ in range(repeats):
        t = np.float32
        x = rng.uniform(0.05, 0.95, (genomes, n)).astype(t)
        y = rng.uniform(0.05, 0.95, (genomes, n)).astype(t)
        theta = rng.uniform(-np.pi, np.pi, (genomes, n)).astype(t)
        v = np.zeros((genomes, n), t)
        omega = np.zeros((genomes, n), t)
        start = time.perf_counter()
        for _ in range(frames - 1):
            x, y, theta, v, omega = e.step(x, y, theta, v, omega)
        rates.append(genomes * n * (frames - 1) / (time.perf_counter() - start))
    print(f"numpy_agent_steps_per_second={statistics.median(rates):.0f} "
          f"genomes={genomes} frames={frames} repeats={repeats} numpy={np.__version__}")


def trajectory(genome_path, init_path, frames):
    genome = json.load(open(genome_path))
    genome = genome["genome"] if isinstance(genome, dict) else genome
    init = json.load(open(init_path))
    n = len(init["x"])
    hidden = (len(genome) - 2) // (4 * n + 3)
    e = Engine([genome], n, hidden, dtype=np.float64)
    state = [np.array([init[k]], dtype=np.float64)
             for k in ("x", "y", "heading", "speed", "angular_speed")]
    print("frame,agent,x,y")
    for f in range(frames):
        if f > 0:
            state = list(e.step(*state))
        for i in range(n):
            print(f"{f},{i},{float(state[0][0, i])!r},{float(state[1][0, i])!r}")


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "bench":
        args = dict(zip(sys.argv[2::2], sys.argv[3::2]))
        bench(int(args.get("--genomes", 128)), int(args.get("--frames", 2000)),
              int(args.get("--repeats", 3)))
    elif len(sys.argv) == 5 and sys.argv[1] == "trajectory":
        trajectory(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    else:
        sys.exit(__doc__)
