"""The oil-spill particle rule of nodes/sensor_sim/src/spill.rs written independently in numpy, as
a researcher would (every particle of a step at once), for nodes/sensor_sim/benches/sim_vs_numpy.rs.

Input (argv[1], JSON): the scenario parameters, the draws of each scenario (origin, wind, tide,
steps: the simulator's own draws, so both sides simulate the same scenarios) and ours (particles
afloat and the final field of each scenario). Each step moves every particle by wind drift, the
tidal current (the Rosenbrock stream function on a C grid, interpolated bilinearly) and a uniform
random walk of variance 2 D dt per axis; a particle that leaves the map is gone; a move onto land or
into a full cell is undone. The one difference: a step resolves the per-cell cap for all particles
at once (a mover is accepted while its target cell, counted before the step's moves, plus the
movers ahead of it stays under the cap) where ours moves particles one after another. The random
streams differ, so fields agree in distribution, not bit for bit: the output gives, per scenario,
the particle counts and the correlation of the two fields.

Single-threaded (numpy's elementwise work is; BLAS is not used). Configurations tried: positions
in float64 and float32. Prints JSON: every configuration's seconds per scenario (median of
`repeats` passes over all scenarios), the best, and the comparison with ours.
"""

import json
import sys
import time

import numpy as np
from scipy.ndimage import gaussian_filter


def bilinear(data, x, y):
    h, w = data.shape
    c0 = np.minimum(x.astype(np.int64), w - 2)
    r0 = np.minimum(y.astype(np.int64), h - 2)
    fx, fy = x - c0.astype(x.dtype), y - r0.astype(y.dtype)
    top = data[r0, c0] * (1 - fx) + data[r0, c0 + 1] * fx
    bottom = data[r0 + 1, c0] * (1 - fx) + data[r0 + 1, c0 + 1] * fx
    return top * (1 - fy) + bottom * fy


class Tide:
    """Face velocities of the Rosenbrock stream function, scaled to the peak speed (cells/s)."""

    def __init__(self, n, orientation, peak, dtype):
        nodes = np.arange(n + 1)
        rr, cc = np.meshgrid(nodes, nodes, indexing="ij")
        if orientation & 1:
            cc = n - cc
        if orientation & 2:
            rr = n - rr
        if orientation & 4:
            rr, cc = cc, rr
        x, y = -2 + 4 * cc / n, -1 + 4 * rr / n
        psi = (1 - x) ** 2 + 100 * (y - x * x) ** 2
        self.n = n
        self.u = psi[1:, :] - psi[:-1, :]  # x-velocity at (x = c, y = r + 1/2)
        self.v = -(psi[:, 1:] - psi[:, :-1])  # y-velocity at (x = c + 1/2, y = r)
        centres = np.arange(n) + 0.5
        cx, cy = np.meshgrid(centres, centres)
        u, v = self.velocity(cx.ravel(), cy.ravel())
        top = np.sqrt(u * u + v * v).max()
        if top > 0:
            self.u *= peak / top
            self.v *= peak / top
        self.u, self.v = self.u.astype(dtype), self.v.astype(dtype)

    def velocity(self, x, y):
        n = self.n
        u = bilinear(self.u, np.clip(x, 0, n), np.clip(y - 0.5, 0, n - 1))
        v = bilinear(self.v, np.clip(x - 0.5, 0, n - 1), np.clip(y, 0, n))
        return u, v


def ranks_within(cells):
    """For each entry, how many earlier entries share its cell (0 for the first)."""
    order = np.argsort(cells, kind="stable")
    sorted_cells = cells[order]
    starts = np.flatnonzero(np.r_[True, sorted_cells[1:] != sorted_cells[:-1]])
    group_start = np.repeat(starts, np.diff(np.r_[starts, len(cells)]))
    ranks = np.empty(len(cells), dtype=np.int64)
    ranks[order] = np.arange(len(cells)) - group_start
    return ranks


def simulate(p, draw, rng, dtype):
    n = p["grid_cells"]
    water = np.ones(n * n, dtype=bool)  # the open-water mask (the bench's parameters)
    cap = p["max_particles_per_cell"]
    dt = p["time_step_s"]
    to_cells = dt / p["cell_size_m"]
    tide = Tide(n, draw["tide_orientation"], draw["tide_speed_mps"] / p["cell_size_m"], dtype)
    drift_x = p["wind_drift_factor"] * draw["wind_mps"][0] * to_cells
    drift_y = p["wind_drift_factor"] * draw["wind_mps"][1] * to_cells
    walk = np.sqrt(6 * p["diffusivity_m2_per_s"] * dt) / p["cell_size_m"]
    per_cell = np.zeros(n * n, dtype=np.int64)
    x = np.empty(0, dtype=dtype)
    y = np.empty(0, dtype=dtype)
    cells = np.empty(0, dtype=np.int64)
    r0, c0 = draw["origin_cell"]

    def release(count, sigma):
        nonlocal x, y, cells
        nx = (c0 + 0.5 + sigma * rng.standard_normal(count)).astype(dtype)
        ny = (r0 + 0.5 + sigma * rng.standard_normal(count)).astype(dtype)
        inside = (nx >= 0) & (ny >= 0) & (nx < n) & (ny < n)
        nx, ny = nx[inside], ny[inside]
        to = ny.astype(np.int64) * n + nx.astype(np.int64)
        ok = water[to] & (per_cell[to] + ranks_within(to) < cap)
        to = to[ok]
        np.add.at(per_cell, to, 1)
        x, y, cells = np.r_[x, nx[ok]], np.r_[y, ny[ok]], np.r_[cells, to]

    release(p["initial_particles"], p["spill_radius_cells"])
    for step in range(draw["steps"]):
        t = step * dt
        scale = dtype(np.cos(2 * np.pi * t / p["tide_period_s"] + draw["tide_phase_rad"]) * dt)
        tu, tv = tide.velocity(x, y)
        nx = x + dtype(drift_x) + scale * tu
        ny = y + dtype(drift_y) + scale * tv
        if walk > 0:
            walk_xy = rng.uniform(-1, 1, (2, len(x))).astype(dtype)
            nx += dtype(walk) * walk_xy[0]
            ny += dtype(walk) * walk_xy[1]
        inside = (nx >= 0) & (ny >= 0) & (nx < n) & (ny < n)
        to = np.where(inside, ny.astype(np.int64) * n + np.where(inside, nx, 0).astype(np.int64), -1)
        per_cell -= np.bincount(cells[~inside], minlength=n * n)
        x, y, nx, ny, cells, to = x[inside], y[inside], nx[inside], ny[inside], cells[inside], to[inside]
        movers = np.flatnonzero((to != cells) & water[to])
        target = to[movers]
        accepted = movers[per_cell[target] + ranks_within(target) < cap]
        stay = np.ones(len(x), dtype=bool)
        stay[accepted] = False
        stay &= to != cells  # blocked movers go back; same-cell moves are kept below
        np.subtract.at(per_cell, cells[accepted], 1)
        np.add.at(per_cell, to[accepted], 1)
        x = np.where(stay, x, nx)
        y = np.where(stay, y, ny)
        cells = np.where(stay, cells, to)
        if len(x) < p["max_particles"]:
            release(min(p["emission_per_step"], p["max_particles"] - len(x)), p["emission_spread_cells"])
    field = gaussian_filter(per_cell.reshape(n, n).astype(np.float32), p["raster_sigma_cells"], mode="reflect", truncate=4.0)
    field[~water.reshape(n, n)] = 0
    lo, hi = field.min(), field.max()
    field = np.clip((field - lo) / (hi - lo), 0, 1) if hi > lo else np.zeros_like(field)
    return len(x), field


def main():
    d = json.load(open(sys.argv[1]))
    p, scenarios, repeats = d["params"], d["scenarios"], d["repeats"]
    configs = {"float64 positions": np.float64, "float32 positions": np.float32}
    times = {name: [] for name in configs}
    results = {}
    for r in range(repeats):
        for name, dtype in configs.items():  # round-robin: a slow spell hits each alike
            rng = np.random.default_rng(d.get("seed", 0) * repeats + r)
            t0 = time.perf_counter()
            out = [simulate(p, s["draw"], rng, dtype) for s in scenarios]
            times[name].append((time.perf_counter() - t0) / len(scenarios))
            results[name] = out
    per_config = [{"config": k, "per_scenario_s": float(np.median(v))} for k, v in times.items()]
    best = min(per_config, key=lambda c: c["per_scenario_s"])
    compared = []
    for s, (count, field) in zip(scenarios, results[best["config"]]):
        ours = np.array(s["ours_field"], dtype=np.float64)
        theirs = field.ravel().astype(np.float64)
        corr = float(np.corrcoef(ours, theirs)[0, 1]) if ours.std() > 0 and theirs.std() > 0 else float("nan")
        compared.append({"seed": s["seed"], "ours_particles": s["ours_particles"], "numpy_particles": int(count), "field_correlation": corr})
    print(json.dumps({"numpy": np.__version__, "configs": per_config, "best": best, "scenarios": compared}))


if __name__ == "__main__":
    main()
