"""Writes core/tests/fixtures/sklearn_policy_reference.json: scikit-learn's
LogisticRegression (multinomial log loss, C = 1) and LinearSVC (hinge loss,
one-vs-rest, C = 1) fitted to two fixed three-class data sets in the
policies' state space (lateral offset, heading error, curvature) — one
separable, one overlapping — for core/tests/core/policy.rs to compare with.
Run: python3 core/scripts/policy_reference.py (needs numpy, scikit-learn)."""
import json
import sys
import warnings

import numpy as np
import sklearn
from sklearn.linear_model import LogisticRegression
from sklearn.svm import LinearSVC


def data_set(separable, seed):
    rng = np.random.RandomState(seed)
    centres = np.array([[-1.0, -0.3, 0.0], [0.0, 0.0, 0.05], [1.0, 0.3, -0.05]])
    spread = 0.15 if separable else 0.6
    x = np.vstack([c + spread * rng.randn(40, 3) for c in centres])
    y = np.repeat([0, 1, 2], 40)
    return x, y


out = {"sklearn": sklearn.__version__, "sets": []}
for name, separable, seed in [("separable", True, 0), ("overlapping", False, 1)]:
    x, y = data_set(separable, seed)
    logistic = LogisticRegression(C=1.0, tol=1e-12, max_iter=100000).fit(x, y)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        svm = LinearSVC(loss="hinge", C=1.0, tol=1e-12, max_iter=10_000_000, dual=True).fit(x, y)
    svm_converged = not any("converge" in str(w.message) for w in caught)
    # The primal objective per one-vs-rest problem: ½‖w̃‖² + C Σ hinge, the
    # bias a penalised weight of a constant feature (intercept_scaling 1).
    svm_objectives = []
    for k in range(3):
        w = np.append(svm.coef_[k], svm.intercept_[k])
        xa = np.hstack([x, np.ones((len(x), 1))])
        t = np.where(y == k, 1.0, -1.0)
        svm_objectives.append(float(0.5 * w @ w + np.maximum(0.0, 1.0 - t * (xa @ w)).sum()))
    probes = x[::17]
    out["sets"].append(
        {
            "name": name,
            "x": x.tolist(),
            "y": y.tolist(),
            "logistic": {
                "coef": logistic.coef_.tolist(),
                "intercept": logistic.intercept_.tolist(),
                "probes": probes.tolist(),
                "probabilities": logistic.predict_proba(probes).tolist(),
            },
            "svm": {
                "coef": svm.coef_.tolist(),
                "intercept": svm.intercept_.tolist(),
                "converged": svm_converged,
                "objectives": svm_objectives,
            },
        }
    )
path = sys.argv[1] if len(sys.argv) > 1 else "core/tests/fixtures/sklearn_policy_reference.json"
json.dump(out, open(path, "w"), indent=1)
print("wrote", path)
