#!/usr/bin/env python3
"""The Python peers of the core benchmark: the same pipeline on the same data.

resample (numpy.interp) -> DTW-align to the first demo with dtaidistance
(window = band + 1, since its window w allows |i - j| < w) -> scikit-learn
GaussianMixture (full covariances, k-means init, same tolerance) on (t, x, y)
-> gmr.GMM.predict at P times. Prints one JSON line per stage (the median
and the least of the repeats), like the Rust benchmark. Input: the JSON
file the benchmark writes.
"""
import json
import sys
import time

import numpy as np
import dtaidistance
from dtaidistance import dtw, dtw_ndim
import sklearn
from sklearn.mixture import GaussianMixture
import gmr
import movement_primitives
from movement_primitives.dmp import DMP
from movement_primitives.promp import ProMP


def resample(demos, points):
    out = []
    for d in demos:
        t = np.asarray(d["t"])
        pos = np.asarray(d["pos"]).reshape(-1, 2)
        q = np.linspace(t[0], t[-1], points)
        out.append((q, np.column_stack([np.interp(q, t, pos[:, 0]), np.interp(q, t, pos[:, 1])])))
    return out


def align(resampled, band):
    ref_t, ref = resampled[0]
    aligned = []
    for _, demo in resampled:
        _, paths = dtw_ndim.warping_paths(ref, demo, window=band + 1, use_c=True)
        path = np.asarray(dtw.best_path(paths))
        sums = np.zeros_like(ref)
        counts = np.zeros(len(ref))
        np.add.at(sums, path[:, 0], demo[path[:, 1]])
        np.add.at(counts, path[:, 0], 1)
        aligned.append(sums / counts[:, None])
    return ref_t, aligned


def rows_of(ref_t, aligned):
    return np.vstack([np.column_stack([ref_t, a]) for a in aligned])


def fit_gmm(rows, k, tol):
    return GaussianMixture(n_components=k, covariance_type="full", tol=tol, reg_covar=1e-6,
                           init_params="kmeans", random_state=0).fit(rows)


def regress(gm, queries):
    model = gmr.GMM(n_components=gm.n_components, priors=gm.weights_, means=gm.means_,
                    covariances=gm.covariances_)
    return model.predict(np.array([0]), queries[:, None])


def dmp_fit_rollout(t, y, points):
    dmp = DMP(n_dims=2, execution_time=t[-1] - t[0], dt=(t[-1] - t[0]) / (points - 1), n_weights_per_dim=30)
    dmp.imitate(t - t[0], y)
    dmp.configure(start_y=y[0], goal_y=y[-1])
    return dmp.open_loop()


def promp_fit_condition(resampled):
    ts = np.array([(t - t[0]) / (t[-1] - t[0]) for t, _ in resampled])
    ys = np.array([y for _, y in resampled])
    promp = ProMP(n_dims=2, n_weights_per_dim=20)
    promp.imitate(ts, ys)
    mean = promp.mean_trajectory(np.linspace(0, 1, 11))
    promp = promp.condition_position(mean[3] + 1.0, y_cov=np.eye(2) * 1e-4, t=0.3, t_max=1.0)
    promp = promp.condition_position(mean[10] + 1.0, y_cov=np.eye(2) * 1e-4, t=1.0, t_max=1.0)
    return promp


def timed(f, repeats):
    f()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def main():
    spec = json.load(open(sys.argv[1]))
    p, band, k, tol, repeats = spec["points"], spec["band"], spec["k"], spec["tolerance"], spec["repeats"]
    demos = spec["demos"]
    resampled = resample(demos, p)
    ref_t, aligned = align(resampled, band)
    rows = rows_of(ref_t, aligned)
    gm = fit_gmm(rows, k, tol)
    queries = np.linspace(ref_t[0], ref_t[-1], p)

    def total():
        r = resample(demos, p)
        t, a = align(r, band)
        g = fit_gmm(rows_of(t, a), k, tol)
        regress(g, np.linspace(t[0], t[-1], p))

    lines = [
        ("dtw_align", "dtaidistance " + dtaidistance.__version__, timed(lambda: align(resampled, band), repeats), None),
        ("gmm_em", "scikit-learn " + sklearn.__version__, timed(lambda: fit_gmm(rows, k, tol), repeats), int(gm.n_iter_)),
        ("gmr", "gmr " + gmr.__version__ + " (means only)", timed(lambda: regress(gm, queries), repeats), None),
        ("total", "dtaidistance + scikit-learn + gmr", timed(total, max(3, repeats // 2)), int(gm.n_iter_)),
        ("dmp", "movement_primitives " + movement_primitives.__version__,
         timed(lambda: dmp_fit_rollout(resampled[0][0], resampled[0][1], p), repeats), None),
        ("promp", "movement_primitives " + movement_primitives.__version__,
         timed(lambda: promp_fit_condition(resampled), max(3, repeats // 4)), None),
    ]
    # The thread pools the peers ran with (numpy's BLAS, OpenMP).
    try:
        import threadpoolctl
        threads = ", ".join(f"{i['internal_api']} {i['num_threads']}" for i in threadpoolctl.threadpool_info())
    except ImportError:
        threads = "unknown"
    for stage, peer, (median, least), iters in lines:
        print(json.dumps({"stage": stage, "peer": peer, "points": p, "demos": len(demos), "k": k,
                          "median_s": median, "least_s": least, "iters": iters,
                          "threads": threads or "1 (no pool)"}))


if __name__ == "__main__":
    main()
