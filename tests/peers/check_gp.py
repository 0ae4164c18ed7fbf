"""Our GP against scikit-learn's GaussianProcessRegressor on the same data (tests/peer_gp.rs).

At fixed hyperparameters: log marginal likelihood and its gradient (relative 1e-6), predictive mean
and std on the grid (absolute 1e-4). Fitted: scikit-learn evaluates the likelihood at the
hyperparameters our optimiser found (within the bounds; equal to the one we report, 1e-6 relative),
and that likelihood is at least scikit-learn's own fit's (C x RBF + White, the authors' initial
values and bounds, 2 restarts), to 1e-6 relative.
"""

import json
import sys

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel


def main():
    d = json.load(open(sys.argv[1]))
    X, y, size = np.array(d["x"]), np.array(d["y"]), d["size"]
    h = d["fixed"]
    kernel = ConstantKernel(h["constant"], (1e-3, 1e3)) * RBF(h["length_scale"], (1e-3, 1e4)) + WhiteKernel(
        h["noise"], (1e-5, 0.1)
    )
    fixed = GaussianProcessRegressor(kernel=kernel, optimizer=None, normalize_y=True).fit(X, y)
    lml, grad = fixed.log_marginal_likelihood(fixed.kernel_.theta, eval_gradient=True)
    failures = []
    if not np.isclose(lml, d["lml"], rtol=1e-6, atol=0):
        failures.append(f"lml {d['lml']!r} vs sklearn {lml!r}")
    if not np.allclose(grad, d["grad"], rtol=1e-6, atol=1e-9):
        failures.append(f"gradient {d['grad']} vs sklearn {list(grad)}")
    rows, cols = np.divmod(np.arange(size * size), size)
    grid = np.stack([rows, cols], axis=1) / (size - 1)
    mean, std = fixed.predict(grid, return_std=True)
    dm = np.abs(mean - np.array(d["mean"])).max()
    ds = np.abs(std - np.array(d["std"])).max()
    if dm > 1e-4:
        failures.append(f"mean differs by up to {dm:.2e}")
    if ds > 1e-4:
        failures.append(f"std differs by up to {ds:.2e}")

    default = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(10.0, (1e-3, 1e4)) + WhiteKernel(0.1, (1e-5, 0.1))
    fitted = GaussianProcessRegressor(kernel=default, normalize_y=True, n_restarts_optimizer=2, random_state=0).fit(X, y)
    theirs = fitted.log_marginal_likelihood_value_
    c, ls, noise = d["fitted"]
    bounds = [(c, 1e-3, 1e3), (ls, 1e-3, 1e4), (noise, 1e-5, 0.1)]
    if not all(lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9) for v, lo, hi in bounds):
        failures.append(f"our fitted hyperparameters {d['fitted']} leave the bounds")
    # scikit-learn's own likelihood at our hyperparameters (theta is their log).
    ours = fixed.log_marginal_likelihood(np.log([c, ls, noise]))
    if not np.isclose(ours, d["fitted_lml"], rtol=1e-6, atol=0):
        failures.append(f"at our fit sklearn computes lml {ours!r}, we report {d['fitted_lml']!r}")
    if ours < theirs - 1e-6 * abs(theirs):
        failures.append(f"our fit reaches lml {ours:.6f} < sklearn's {theirs:.6f} ({fitted.kernel_})")
    print(
        f"n={len(y)}: lml {lml:.6f}, max |mean diff| {dm:.1e}, max |std diff| {ds:.1e}; "
        f"fitted lml ours (as sklearn computes it) {ours:.6f} vs sklearn {theirs:.6f}"
    )
    for f in failures:
        print("FAIL", f)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
