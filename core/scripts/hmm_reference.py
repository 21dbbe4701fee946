#!/usr/bin/env python3
"""Writes core/tests/fixtures/hmmlearn_reference.json: hmmlearn's GaussianHMM
(full covariances, maximum likelihood: covars_prior=0, covars_weight=1, no
Dirichlet priors) on fixed synthetic data, from a fixed initial model, so the
Rust `hmm` module can be checked against its numbers: the forward
log-likelihood, the Viterbi path and its log-probability, the posteriors, and
the model and log-likelihood history after Baum-Welch iterations.

Run (needs hmmlearn 0.3.3, numpy):
    python3 -m venv /tmp/hmmenv && /tmp/hmmenv/bin/pip install hmmlearn==0.3.3
    /tmp/hmmenv/bin/python core/scripts/hmm_reference.py
"""
import json
import os

import numpy as np
from hmmlearn.hmm import GaussianHMM


def sample(rng, start, trans, means, covs, n):
    """A sequence of n observations from the HMM."""
    states, obs = [], []
    s = rng.choice(len(start), p=start)
    for _ in range(n):
        states.append(int(s))
        obs.append(rng.multivariate_normal(means[s], covs[s]))
        s = rng.choice(len(start), p=trans[s])
    return np.array(obs), states


def case(name, rng, true, init, lengths, iterations):
    seqs = [sample(rng, *true, n)[0] for n in lengths]
    x = np.concatenate(seqs)
    model = GaussianHMM(
        n_components=len(init[0]), covariance_type="full", min_covar=0.0,
        startprob_prior=1.0, transmat_prior=1.0, means_prior=0, means_weight=0,
        covars_prior=0.0, covars_weight=1, n_iter=iterations, tol=-np.inf,
        params="stmc", init_params="", implementation="log")
    model.startprob_, model.transmat_, model.means_, model.covars_ = [np.array(a, float) for a in init]
    initial = {
        "log_likelihood": float(model.score(x, lengths)),
        "log_likelihood_per_sequence": [float(model.score(s)) for s in seqs],
    }
    logprob, path = model.decode(seqs[0], algorithm="viterbi")
    initial["viterbi_log_probability"] = float(logprob)
    initial["viterbi_path"] = [int(p) for p in path]
    initial["posteriors_first_sequence"] = model.predict_proba(seqs[0]).tolist()
    model.fit(x, lengths)
    return {
        "name": name,
        "sequences": [s.tolist() for s in seqs],
        "initial_model": {
            "start": np.array(init[0], float).tolist(),
            "transitions": np.array(init[1], float).tolist(),
            "means": np.array(init[2], float).tolist(),
            "covariances": np.array(init[3], float).tolist(),
        },
        "initial": initial,
        "iterations": iterations,
        "history": [float(v) for v in model.monitor_.history],
        "fitted_model": {
            "start": model.startprob_.tolist(),
            "transitions": model.transmat_.tolist(),
            "means": model.means_.tolist(),
            "covariances": model.covars_.tolist(),
        },
        "fitted_log_likelihood": float(model.score(x, lengths)),
    }


def main():
    rng = np.random.default_rng(20261214)
    eye = np.eye(2)
    # A left-right model of three strokes (what segmentation uses).
    lr_true = (
        [1.0, 0.0, 0.0],
        [[0.95, 0.05, 0.0], [0.0, 0.95, 0.05], [0.0, 0.0, 1.0]],
        np.array([[0.0, 0.0], [3.0, 1.0], [1.0, 4.0]]),
        [0.3 * eye, np.array([[0.4, 0.1], [0.1, 0.2]]), 0.25 * eye],
    )
    lr_init = (
        [1.0, 0.0, 0.0],
        [[0.9, 0.1, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]],
        [[0.5, 0.2], [2.0, 2.0], [1.5, 3.0]],
        [eye, eye, eye],
    )
    # An ergodic model with correlated emissions.
    erg_true = (
        [0.5, 0.5],
        [[0.8, 0.2], [0.3, 0.7]],
        np.array([[-1.0, 0.5], [2.0, -0.5]]),
        [np.array([[0.5, 0.3], [0.3, 0.4]]), np.array([[0.3, -0.1], [-0.1, 0.6]])],
    )
    erg_init = (
        [0.6, 0.4],
        [[0.7, 0.3], [0.4, 0.6]],
        [[-0.5, 0.0], [1.0, 0.0]],
        [eye, eye],
    )
    out = {
        "generator": "core/scripts/hmm_reference.py (hmmlearn 0.3.3, GaussianHMM full, ML)",
        "cases": [
            case("left_right", rng, lr_true, lr_init, [60, 80, 50], 8),
            case("ergodic", rng, erg_true, erg_init, [120, 90], 8),
        ],
    }
    path = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "hmmlearn_reference.json")
    with open(path, "w") as f:
        json.dump(out, f)
    print("wrote", os.path.normpath(path))


if __name__ == "__main__":
    main()
