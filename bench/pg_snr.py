#!/usr/bin/env python3
"""pg_snr.py: how detectable is the policy gradient in an experiment's data?

Reads the newest checkpoint of DIR/experiment.db (its replay database and its learner), takes
the standardised exploration noise z = (u - mu) / sigma of every stored sample (mu: the actor
of the checkpoint; exact when the actor did not learn, e.g. learn.learner.actor_warmup 1e12),
the Monte-Carlo discounted return G of every sample (per learner step, gamma given) and a
baseline (the mean, or least squares on the standardised state: an idealised linear critic),
and prints t-statistics of the score-function estimate E[(G - b) z_k x_j] of the gradient of a
linear actor's weight (output k, state feature j), and of the velocity-lead direction
(u_k = T * qdot of output k's joints, docs/learning.md). |t| > 3 is a gradient the data shows;
|t| ~ 1 is noise. Samples within 5 / (1 - gamma) steps of an episode's end are left out (their
returns are cut).

usage: bench/pg_snr.py DIR [--gamma G ...] [--matrix]
(numpy from Debian's python3-numpy, which ./lab deps installs: run it with /usr/bin/python3 where
another python3 comes first on PATH)
"""
import argparse
import json
import math
import sqlite3
import struct
import sys

import numpy as np

OUTPUTS = [[10], [11], [12], [13], [14], [15], [8, 9], [16, 17]]  # jobs/experiment.cc
QDOT = 27  # the 47-dim state: gravity 3, lin_vel 3, ang_vel 3, q 18, qdot 18, touch 2


def read_replay(blob):
    b = bytes(blob)
    if b[:4] != b"BLRB":
        sys.exit("pg_snr: the checkpoint's replay database has no BLRB header")
    _version, _cap, sd, ad, size = struct.unpack_from("<5I", b, 4)
    pos = 4 + 20 + 16
    X, U, R, F = [], [], [], []
    prev = None
    for _ in range(size):
        f = b[pos]
        pos += 1
        if f & 0x80:
            x = np.frombuffer(b, "<f8", sd, pos)
            pos += 8 * sd
        else:
            x = prev
        u = np.frombuffer(b, "<f8", ad, pos)
        pos += 8 * ad
        _logp, r = struct.unpack_from("<2d", b, pos)
        pos += 16
        prev = np.frombuffer(b, "<f8", sd, pos)
        pos += 8 * sd
        X.append(x)
        U.append(u)
        R.append(r)
        F.append(f & 7)
    return np.array(X), np.array(U), np.array(R), np.array(F)


def actor_mean(actor, X):
    net = actor["net"]
    sizes, p = net["sizes"], np.array(net["params"])
    sc = actor["scaler"]
    Y = (X - np.array(sc["mean"])) / np.array(sc["scale"])
    if "input_mask" in actor:
        Y = Y * np.array(actor["input_mask"])
    off = 0
    for layer in range(len(sizes) - 1):
        n_in, n_out = sizes[layer], sizes[layer + 1]
        W = p[off:off + n_in * n_out].reshape(n_in, n_out).T  # column-major n_out x n_in
        off += n_in * n_out
        bias = p[off:off + n_out]
        off += n_out
        Y = Y @ W.T + bias
        if layer < len(sizes) - 2:
            Y = 1.0 / (1.0 + np.exp(-Y))
    lo, hi = np.array(actor["a_min"]), np.array(actor["a_max"])
    return 0.5 * (hi + lo) + 0.5 * (hi - lo) * Y


def noise_std(actor, X):
    """s(x) per sample and output: sigma, or with "noise": "state_dependent" (gSDE,
    learn/rl_policy.h) sigma * sqrt(sum_j C_kj xs_j^2 / n_k + 0.2^2) over the inputs output k sees"""
    sigma = np.array(actor["sigma"])
    if actor.get("noise") != "state_dependent":
        return np.tile(sigma, (len(X), 1))
    sc = actor["scaler"]
    Xs = (X - np.array(sc["mean"])) / np.array(sc["scale"])
    C = np.array(actor["weight_mask"]) if "weight_mask" in actor else np.ones((len(sigma), X.shape[1]))
    if "input_mask" in actor:
        C = C * np.array(actor["input_mask"])
    n = np.maximum(C.sum(axis=1), 1.0)
    return sigma * np.sqrt((Xs ** 2) @ C.T / n + 0.2 ** 2)


BLOCK = 1


def tstat(v):
    """t of the mean of v; with --block N over the sums of N consecutive samples (samples whose
    noise is held together, state-dependent exploration's, are not independent)"""
    if BLOCK > 1:
        n = len(v) // BLOCK
        v = v[:n * BLOCK].reshape(n, BLOCK).sum(axis=1)
    s = v.std()
    return 0.0 if s == 0 or len(v) < 2 else v.mean() / (s / math.sqrt(len(v)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--gamma", type=float, nargs="+", default=[0.8, 0.9, 0.95, 0.98])
    ap.add_argument("--matrix", action="store_true", help="print t of every (output, feature)")
    ap.add_argument("--block", type=int, default=1,
                    help="t over sums of this many consecutive samples (e.g. learner.sde_period)")
    a = ap.parse_args()
    global BLOCK
    BLOCK = max(1, a.block)
    try:
        db = sqlite3.connect(f"file:{a.dir}/experiment.db?mode=ro", uri=True)
        row = db.execute("select episode, learner, replay from checkpoints "
                         "order by episode desc limit 1").fetchone()
    except sqlite3.Error as e:
        sys.exit(f"pg_snr: {a.dir}/experiment.db: {e}")
    if row is None:
        sys.exit(f"pg_snr: {a.dir}/experiment.db: no checkpoint")
    episode, learner, replay = row
    actor = json.loads(learner)["actor"]
    X, U, R, F = read_replay(replay)
    sigma = np.array(actor["sigma"])
    S = noise_std(actor, X)
    Z = (U - actor_mean(actor, X)) * sigma / S ** 2  # the score's scale: (u - mu) / sigma at s = sigma
    sc = actor["scaler"]
    Xs = (X - np.array(sc["mean"])) / np.array(sc["scale"])
    lead = np.zeros(len(R))
    for k, js in enumerate(OUTPUTS):
        lead += Z[:, k] * np.mean([Xs[:, QDOT + j] for j in js], axis=0)
    ends = np.where(F != 0)[0]
    print(f"{a.dir}: checkpoint after episode {episode}, {len(R)} samples, "
          f"{len(ends)} episode ends, {int((F & 1).sum())} falls")
    for gamma in a.gamma:
        G = np.zeros(len(R))
        g = 0.0
        for t in range(len(R) - 1, -1, -1):
            if F[t]:
                g = 0.0
            g = R[t] + gamma * g
            G[t] = g
        keep = np.zeros(len(R), bool)
        start = 0
        for e in ends:
            keep[start:max(start, e - int(5 / (1 - gamma)))] = True
            start = e + 1
        if keep.sum() < 100:
            print(f"gamma {gamma}: fewer than 100 samples far enough from an episode's end")
            continue
        Phi = np.c_[np.ones(len(R)), Xs]
        w, *_ = np.linalg.lstsq(Phi[keep], G[keep], rcond=None)
        A0 = (G - G[keep].mean())[keep]
        A1 = (G - Phi @ w)[keep]
        ev = 1 - A1.var() / G[keep].var()
        print(f"gamma {gamma}: {keep.sum()} samples, G {G[keep].mean():.2f} ± {G[keep].std():.2f}; "
              f"lead direction t = {tstat(A0 * lead[keep]):.2f} (mean baseline), "
              f"{tstat(A1 * lead[keep]):.2f} (linear baseline, EV {ev:.2f}); "
              f"bias t = {' '.join(f'{tstat(A1 * Z[keep, k]):.1f}' for k in range(8))}")
        if a.matrix:
            np.set_printoptions(precision=1, suppress=True, linewidth=250)
            T = np.array([[tstat(A1 * Z[keep, k] * Xs[keep, j]) for j in range(Xs.shape[1])]
                          for k in range(8)])
            print("  t of (output k, feature j), rows k, columns the 47 features:")
            print(T)


if __name__ == "__main__":
    main()
