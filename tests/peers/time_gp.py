"""Times scikit-learn's GP step on the data of benches/gp_vs_sklearn.rs: fit (C x RBF + White,
2 restarts, normalize_y) on n observations and predict mean and std on every grid cell, with its
BLAS on 1 and on 2 threads (threadpoolctl; the configurations taken in turn, so that a slow spell
of the machine hits each alike); prints as JSON each configuration's median seconds of `repeats`
runs, the best one, and the log marginal likelihood reached."""

import json
import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel


def main():
    d = json.load(open(sys.argv[1]))
    X, y, size, repeats = np.array(d["x"]), np.array(d["y"]), d["size"], d["repeats"]
    rows, cols = np.divmod(np.arange(size * size), size)
    grid = np.stack([rows, cols], axis=1) / (size - 1)
    times = {threads: [] for threads in (1, 2)}
    for r in range(repeats):
        for threads in times:
            with threadpool_limits(limits=threads):
                t0 = time.perf_counter()
                kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(10.0, (1e-3, 1e4)) + WhiteKernel(0.1, (1e-5, 0.1))
                gp = GaussianProcessRegressor(kernel=kernel, normalize_y=True, n_restarts_optimizer=2, random_state=r)
                gp.fit(X, y)
                gp.predict(grid, return_std=True)
                times[threads].append(time.perf_counter() - t0)
    configs = [{"config": f"BLAS {t} thread{'s' if t > 1 else ''}", "threads": t, "median_s": float(np.median(v))}
               for t, v in times.items()]
    best = min(configs, key=lambda c: c["median_s"])
    print(json.dumps({"configs": configs, "best": best, "lml": float(gp.log_marginal_likelihood_value_)}))

if __name__ == "__main__":
    main()
