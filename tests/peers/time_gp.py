"""Times scikit-learn's GP step on the data of benches/gp_vs_sklearn.rs: fit (C x RBF + White,
2 restarts, normalize_y) on n observations and predict mean and std on every grid cell; prints the
median seconds of `repeats` runs as JSON."""

import json
import sys
import time

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel


def main():
    d = json.load(open(sys.argv[1]))
    X, y, size, repeats = np.array(d["x"]), np.array(d["y"]), d["size"], d["repeats"]
    rows, cols = np.divmod(np.arange(size * size), size)
    grid = np.stack([rows, cols], axis=1) / (size - 1)
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(10.0, (1e-3, 1e4)) + WhiteKernel(0.1, (1e-5, 0.1))
        gp = GaussianProcessRegressor(kernel=kernel, normalize_y=True, n_restarts_optimizer=2, random_state=r)
        gp.fit(X, y)
        gp.predict(grid, return_std=True)
        times.append(time.perf_counter() - t0)
    print(json.dumps({"median_s": float(np.median(times)), "lml": float(gp.log_marginal_likelihood_value_)}))


if __name__ == "__main__":
    main()
