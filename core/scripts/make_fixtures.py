#!/usr/bin/env python3
"""Regenerates the committed reference values the core's tests compare with.

- dtaidistance_fixtures.json: random 1-D/2-D/3-D sequences and the DTW
  distances dtaidistance reports for them (its distance is sqrt of the summed
  squared Euclidean costs), unbanded and with a window.
- sklearn_lasa_ll.json: scikit-learn GaussianMixture's mean log-likelihood per
  sample (`score(X)`) on every LASA shape, with the data preparation the Rust
  test repeats: every 10th sample of each of the 7 demos, rows (t, x, y),
  K = 6, full covariances, k-means init, tol 1e-3, reg_covar 1e-6, seed 0.

Run through core/scripts/peers.sh (it makes the venv):
    core/scripts/peers.sh fixtures
"""
import json
import os
import sys

import numpy as np
from dtaidistance import dtw, dtw_ndim
from sklearn.mixture import GaussianMixture
from scipy.io import loadmat

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "tests", "fixtures")


def dtaidistance_fixtures():
    rng = np.random.default_rng(42)
    cases = []
    for dim in (1, 2, 3):
        for n, m in ((5, 5), (12, 9), (30, 30), (40, 33), (17, 25)):
            a = rng.normal(size=(n, dim)).cumsum(axis=0)
            b = rng.normal(size=(m, dim)).cumsum(axis=0)
            if dim == 1:
                full = dtw.distance(a[:, 0].copy(), b[:, 0].copy(), use_c=False)
            else:
                full = dtw_ndim.distance(a, b, use_c=False)
            case = {"dim": dim, "a": a.ravel().tolist(), "b": b.ravel().tolist(),
                    "unbanded": float(full)}
            if n == m:
                # dtaidistance's window w allows |i - j| < w, i.e. radius w - 1.
                window = 3
                if dim == 1:
                    banded = dtw.distance(a[:, 0].copy(), b[:, 0].copy(), window=window, use_c=False)
                else:
                    banded = dtw_ndim.distance(a, b, window=window, use_c=False)
                case["window"] = window
                case["banded"] = float(banded)
            cases.append(case)
    return {"source": "dtaidistance " + __import__("dtaidistance").__version__, "cases": cases}


def lasa_rows(path):
    mat = loadmat(path)
    rows = []
    for demo in mat["demos"][0]:
        d = demo[0][0]
        pos, t = d["pos"], d["t"]
        for i in range(0, pos.shape[1], 10):
            rows.append([t[0, i], pos[0, i], pos[1, i]])
    return np.array(rows)


def sklearn_fixtures(lasa_dir):
    import sklearn
    out = {}
    for name in sorted(f[:-4] for f in os.listdir(lasa_dir) if f.endswith(".mat")):
        x = lasa_rows(os.path.join(lasa_dir, name + ".mat"))
        gm = GaussianMixture(n_components=6, covariance_type="full", tol=1e-3,
                             reg_covar=1e-6, max_iter=100, init_params="kmeans",
                             random_state=0).fit(x)
        out[name] = {"mean_log_likelihood": float(gm.score(x)), "iterations": int(gm.n_iter_)}
    return {"source": "scikit-learn " + sklearn.__version__, "k": 6, "subsample": 10, "shapes": out}


def main():
    lasa_dir = sys.argv[1]
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, "dtaidistance_fixtures.json"), "w") as f:
        json.dump(dtaidistance_fixtures(), f, indent=1)
    with open(os.path.join(OUT, "sklearn_lasa_ll.json"), "w") as f:
        json.dump(sklearn_fixtures(lasa_dir), f, indent=1)


if __name__ == "__main__":
    main()
