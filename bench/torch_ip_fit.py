#!/usr/bin/python3
"""torch_ip_fit: the reference trainer of bench_ip_fit — PyTorch (Debian's python3-torch) with
Adam on the arrays bench_ip_fit exported (the inverse-prediction fit's standardised, augmented
training set and the C++ network's initial weights), the same architecture (inputs → 100
sigmoid → 18 linear), the same loss (mean over samples and outputs of ((ŷ − y)·unit)², servo
units²), timed to the same thresholds (5 and 1). float64 and float32, full batch and
mini-batches, a small grid of learning rates each; the best of each grid is reported.

  /usr/bin/python3 bench/torch_ip_fit.py DIR [--seconds S] [--threads N] [--batch B]
      [--lr-full A,B,..] [--lr-mini A,B,..] [--epochs-full E] [--epochs-mini E]
      [--dtypes float64,float32] [--init ours|torch]

Progress on stderr, one JSON line on stdout.
"""
import argparse
import json
import os
import sys
import time


def die(msg):
    print(f"torch_ip_fit: {msg}", file=sys.stderr)
    sys.exit(2)


# one BLAS thread unless told otherwise (the C++ side runs on one thread; read at import)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
try:
    import numpy as np
    import torch
except ImportError as e:  # the bench script installs python3-torch
    die(f"{e} (install Debian's python3-torch: apt-get install -y python3-torch)")


def floats(s, what):
    try:
        v = [float(x) for x in s.split(",")]
    except ValueError:
        die(f"{what}: expected comma-separated numbers, got '{s}'")
    if not v or any(not x > 0 for x in v):
        die(f"{what}: expected positive numbers, got '{s}'")
    return v


def load(d):
    try:
        meta = json.load(open(os.path.join(d, "meta.json")))
        arrays = {k: np.load(os.path.join(d, k + ".npy")) for k in ("X", "Y", "unit", "params0")}
    except (OSError, ValueError) as e:
        die(f"{d}: cannot read the exported arrays ({e}); run bench_ip_fit --export {d}")
    if meta.get("format") != "bipedlab-ip-fit-arrays" or meta.get("version") != 1:
        die(f"{d}/meta.json: expected format bipedlab-ip-fit-arrays version 1")
    sizes = meta["sizes"]
    X, Y, unit, p = arrays["X"], arrays["Y"], arrays["unit"], arrays["params0"]
    if len(sizes) != 3 or X.shape[1] != sizes[0] or Y.shape != (X.shape[0], sizes[2]) \
            or unit.shape != (sizes[2],) \
            or p.shape != (sizes[1] * sizes[0] + sizes[1] + sizes[2] * sizes[1] + sizes[2],):
        die(f"{d}: the arrays' shapes do not match the sizes {sizes}")
    return meta, X, Y, unit, p


def make_net(sizes, p, init, dtype):
    n_in, h, n_out = sizes
    net = torch.nn.Sequential(torch.nn.Linear(n_in, h), torch.nn.Sigmoid(),
                              torch.nn.Linear(h, n_out)).to(dtype)
    if init == "ours":
        # the C++ layout: per layer the weights (out × in, column-major), then the biases
        o = 0
        with torch.no_grad():
            for lin, (fi, fo) in ((net[0], (n_in, h)), (net[2], (h, n_out))):
                w = p[o:o + fi * fo].reshape((fo, fi), order="F")
                o += fi * fo
                lin.weight.copy_(torch.from_numpy(np.ascontiguousarray(w)))
                lin.bias.copy_(torch.from_numpy(p[o:o + fo].copy()))
                o += fo
    else:
        torch.manual_seed(1)
        for lin in (net[0], net[2]):
            lin.reset_parameters()
    return net


def loaded_blas():
    """the BLAS library this process runs on (Debian's torch uses the libblas.so.3 alternative:
    the reference BLAS unless an optimised one such as OpenBLAS is installed)"""
    torch.ones(2, 2, dtype=torch.float64) @ torch.ones(2, 2, dtype=torch.float64)
    libs = set()
    try:
        for line in open("/proc/self/maps"):
            path = line.split()[-1]
            if "blas" in path.lower() or "mkl" in path.lower():
                libs.add(os.path.realpath(path))
    except OSError:
        pass
    return sorted(libs)


def mse_of(out, y, w2):
    # mean over samples and outputs of ((ŷ − y) · unit)²: servo units²
    return (((out - y) ** 2) * w2).mean()


def run(meta, X, Y, w2, p, dtype, batch, lr, seconds, init, max_epochs=None, thresholds=(5.0, 1.0)):
    """Adam to the lower threshold (or the time limit, or max_epochs); time of each crossing."""
    net = make_net(meta["sizes"], p, init, dtype)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(int(meta.get("seed", 1)))
    n = X.shape[0]
    full = batch >= n
    t_at, c_at, e_at = [-1.0, -1.0], [-1.0, -1.0], [-1, -1]
    best = float("inf")
    t0, c0 = time.perf_counter(), time.process_time()
    epoch = 0

    def seen(mse, ep):
        nonlocal best
        best = min(best, mse)
        for k, th in enumerate(thresholds):
            if t_at[k] < 0 and mse < th:
                t_at[k] = time.perf_counter() - t0
                c_at[k] = time.process_time() - c0
                e_at[k] = ep

    if not full:
        with torch.no_grad():
            seen(mse_of(net(X), Y, w2).item(), 0)
    while True:
        if t_at[-1] >= 0 or (max_epochs is not None and epoch >= max_epochs):
            break
        if time.perf_counter() - t0 > seconds:
            break
        if full:
            # the loss of the current parameters, then one step (as iRprop+ on our side)
            opt.zero_grad(set_to_none=True)
            loss = mse_of(net(X), Y, w2)
            loss.backward()
            m = loss.item()
            if m != m:
                return {"ok": False, "error": f"diverged at epoch {epoch}"}
            seen(m, epoch)
            if t_at[-1] >= 0:
                break
            opt.step()
            epoch += 1
        else:
            perm = torch.randperm(n, generator=gen)
            for s in range(0, n - batch + 1, batch):
                idx = perm[s:s + batch]
                opt.zero_grad(set_to_none=True)
                loss = mse_of(net(X[idx]), Y[idx], w2)
                loss.backward()
                opt.step()
            epoch += 1
            with torch.no_grad():  # the MSE over the whole set after each epoch (as ours)
                m = mse_of(net(X), Y, w2).item()
            if m != m:
                return {"ok": False, "error": f"diverged at epoch {epoch}"}
            seen(m, epoch)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"ok": True, "seconds": total, "cpu_seconds": cpu, "epochs": epoch, "mse": best,
            "seconds_to_5": t_at[0], "seconds_to_1": t_at[1],
            "cpu_seconds_to_5": c_at[0], "cpu_seconds_to_1": c_at[1],
            "epochs_to_5": e_at[0], "epochs_to_1": e_at[1]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--seconds", type=float, default=120.0, help="time limit of one run")
    ap.add_argument("--threads", type=int, default=None, help="default: the C++ side's")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr-full", default="1e-2,3e-2")
    ap.add_argument("--lr-mini", default="1e-3,3e-3,1e-2")
    ap.add_argument("--epochs-full", type=int, default=200)
    ap.add_argument("--epochs-mini", type=int, default=5)
    ap.add_argument("--dtypes", default="float64,float32")
    ap.add_argument("--modes", default="full,mini")
    ap.add_argument("--init", choices=("ours", "torch"), default="ours",
                    help="the C++ network's initial weights (default) or PyTorch's own")
    a = ap.parse_args()
    if a.seconds <= 0 or a.batch < 1 or a.epochs_full < 1 or a.epochs_mini < 1:
        die("--seconds, --batch, --epochs-full and --epochs-mini must be positive")
    meta, X0, Y0, unit, p = load(a.dir)
    threads = a.threads if a.threads is not None else int(meta.get("threads", 1))
    if threads < 1:
        die(f"--threads: expected >= 1, got {threads}")
    torch.set_num_threads(threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass
    dtypes = []
    for name in a.dtypes.split(","):
        if name not in ("float64", "float32"):
            die(f"--dtypes: expected float64 and/or float32, got '{name}'")
        dtypes.append(name)
    modes = a.modes.split(",")
    if any(m not in ("full", "mini") for m in modes):
        die(f"--modes: expected full and/or mini, got '{a.modes}'")
    lr_full, lr_mini = floats(a.lr_full, "--lr-full"), floats(a.lr_mini, "--lr-mini")
    n = X0.shape[0]
    out = {"bench": "torch_ip_fit", "torch": torch.__version__, "numpy": np.__version__,
           "threads": torch.get_num_threads(), "samples": n, "sizes": meta["sizes"],
           "init": a.init, "seconds_limit": a.seconds, "batch": a.batch, "runs": [],
           "epoch_seconds": {}, "epoch_cpu_seconds": {}}
    out["blas"] = loaded_blas()
    for name in dtypes:
        dt = getattr(torch, name)
        X, Y = torch.from_numpy(X0).to(dt), torch.from_numpy(Y0).to(dt)
        w2 = torch.from_numpy(unit ** 2).to(dt)
        for mode in modes:
            batch = n if mode == "full" else a.batch
            for lr in (lr_full if mode == "full" else lr_mini):
                r = run(meta, X, Y, w2, p, dt, batch, lr, a.seconds, a.init)
                r.update({"dtype": name, "mode": mode, "lr": lr, "batch": batch})
                out["runs"].append(r)
                if r["ok"]:
                    print(f"  torch {name} {mode} lr {lr:g}: MSE<5 {r['seconds_to_5']:7.2f}s "
                          f"(epoch {r['epochs_to_5']}), MSE<1 {r['seconds_to_1']:7.2f}s "
                          f"(epoch {r['epochs_to_1']}), best MSE {r['mse']:.3g}",
                          file=sys.stderr)
                else:
                    print(f"  torch {name} {mode} lr {lr:g}: {r['error']}", file=sys.stderr)
            # a fixed number of epochs (no target): the cost of one epoch
            ep = a.epochs_full if mode == "full" else a.epochs_mini
            lr = (lr_full if mode == "full" else lr_mini)[0]
            r = run(meta, X, Y, w2, p, dt, batch, lr, 1e9, a.init, max_epochs=ep,
                    thresholds=(-1.0, -1.0))
            out["epoch_seconds"][f"{name}_{mode}"] = r["seconds"] / ep
            out["epoch_cpu_seconds"][f"{name}_{mode}"] = r["cpu_seconds"] / ep
            print(f"  torch {name} {mode} per epoch: {r['seconds'] / ep * 1e3:.3f} ms "
                  f"(CPU {r['cpu_seconds'] / ep * 1e3:.3f} ms)", file=sys.stderr)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
