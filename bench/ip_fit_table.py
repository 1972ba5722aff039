#!/usr/bin/python3
"""ip_fit_table: the comparison table of bench/run's ip_fit benchmark — bench_ip_fit (ours) and
torch_ip_fit.py (PyTorch Adam) run side by side REPEATS times; per threshold the fastest of each
side, the speed-up (PyTorch time / ours) as median [min-max] over the repeats, the grid behind
it, and the time of one epoch. Wall time is what the goal is judged on; CPU time (less sensitive
to other load on the machine) is printed beside it.

  /usr/bin/python3 bench/ip_fit_table.py DIR REPEATS LIMIT_S
"""
import json
import os
import statistics
import sys

KEYS = (("5", "MSE < 5 (thesis)"), ("1", "MSE < 1 (ours)"))


def load(d, name, i):
    path = os.path.join(d, f"{name}_{i}.json")
    try:
        lines = [l for l in open(path) if l.strip()]
        return json.loads(lines[-1])
    except (OSError, ValueError, IndexError) as e:
        print(f"ip_fit_table: cannot read {path}: {e}", file=sys.stderr)
        sys.exit(2)


def label_ours(r):
    return "ours iRprop+ full batch" if r["method"] == "rprop" else \
        f"ours Adam batch {r['batch']} lr {r['lr']:g}"


def label_torch(r):
    b = "full batch" if r["mode"] == "full" else f"batch {r['batch']}"
    return f"torch {r['dtype']} Adam {b} lr {r['lr']:g}"


def best(runs, label, key, clock):
    """fastest run to the threshold: (seconds, label), or (None, '') if none reached it"""
    f = f"{clock}seconds_to_{key}"
    ok = [(r[f], label(r)) for r in runs if r.get("ok") and r.get(f, -1) >= 0]
    return min(ok) if ok else (None, "")


def stat(xs):
    """'median [min-max]' of the values that exist, with how many are missing"""
    have = [x for x in xs if x is not None]
    if not have:
        return "never", None
    m = statistics.median(have)
    s = f"{m:7.2f} [{min(have):.2f}-{max(have):.2f}]"
    if len(have) < len(xs):
        s += f" ({len(xs) - len(have)} never)"
    return s, m


def main():
    if len(sys.argv) != 4:
        print("usage: ip_fit_table.py DIR REPEATS LIMIT_S", file=sys.stderr)
        sys.exit(2)
    d, n, limit = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    ours = [load(d, "ours", i) for i in range(1, n + 1)]
    torch = [load(d, "torch", i) for i in range(1, n + 1)]
    o0, t0 = ours[0], torch[0]
    print(f"dataset: {o0['dataset_samples']} samples -> {o0['train_samples']} training columns "
          f"(horizon {o0['horizon_steps']}, x{o0['augment'] + 1} noise {o0['augment_noise']}), "
          f"network {'-'.join(map(str, o0['sizes']))} ({o0['params']} parameters), initial MSE "
          f"{o0['initial_mse']:.1f} servo units^2")
    print(f"ours: Eigen, float64, {o0['threads']} thread; PyTorch {t0['torch']}, "
          f"{t0['threads']} thread, BLAS {', '.join(os.path.basename(b) for b in t0['blas'])}")
    print(f"Eigen GEMM 512 peak: {stat([o['eigen_gemm_512_gflops'] for o in ours])[0]} GFLOP/s; "
          f"our full-batch epoch: {stat([o['full_batch_gflops'] for o in ours])[0]} GFLOP/s "
          f"(CPU time: {stat([o['full_batch_gflops_cpu'] for o in ours])[0]})")
    print(f"{n} repeats side by side, time limit {limit:g} s per run; figures: median [min-max]")
    summary = {"bench": "ip_fit_vs_torch", "repeats": n, "limit_s": limit}
    for clock, title in (("", "wall"), ("cpu_", "CPU")):
        print(f"\n{'time to threshold (' + title + ' s)':34s} {'ours (fastest)':>28s} "
              f"{'PyTorch (fastest)':>28s} {'speed-up torch/ours':>26s}")
        for key, name in KEYS:
            ob = [best(o["runs"], label_ours, key, clock) for o in ours]
            tb = [best(t["runs"], label_torch, key, clock) for t in torch]
            ratios = []
            for (os_, _), (ts, _) in zip(ob, tb):
                if os_ is None:
                    ratios.append(None)
                elif ts is None:  # PyTorch never reached it: at least limit / ours
                    ratios.append(limit / os_)
                else:
                    ratios.append(ts / os_)
            so, mo = stat([x for x, _ in ob])
            st, mt = stat([x for x, _ in tb])
            sr, mr = stat(ratios)
            lower = any(t is None and o is not None for (o, _), (t, _) in zip(ob, tb))
            print(f"{name:34s} {so:>28s} {st:>28s} {('>= ' if lower else '') + sr:>26s}")
            winners = sorted({l for _, l in ob if l}), sorted({l for _, l in tb if l})
            print(f"{'':34s}   fastest: {'; '.join(winners[0]) or '-'} | "
                  f"{'; '.join(winners[1]) or '-'}")
            summary[f"{clock}ours_s_to_{key}"] = mo
            summary[f"{clock}torch_s_to_{key}"] = mt
            summary[f"{clock}speedup_to_{key}"] = mr
            summary[f"{clock}speedup_to_{key}_range"] = \
                [min(r for r in ratios if r is not None), max(r for r in ratios if r is not None)] \
                if any(r is not None for r in ratios) else None
    # every configuration of the grids
    print(f"\n{'configuration':44s} {'wall s to MSE<5':>26s} {'wall s to MSE<1':>26s} "
          f"{'epochs to 1':>12s}")
    configs = [(label_ours(r), [o["runs"][j] for o in ours]) for j, r in enumerate(o0["runs"])]
    configs += [(label_torch(r), [t["runs"][j] for t in torch]) for j, r in enumerate(t0["runs"])]
    for label, rs in configs:
        c5 = stat([r["seconds_to_5"] if r.get("ok") and r["seconds_to_5"] >= 0 else None
                   for r in rs])[0]
        c1 = stat([r["seconds_to_1"] if r.get("ok") and r["seconds_to_1"] >= 0 else None
                   for r in rs])[0]
        e1 = [r["epochs_to_1"] for r in rs if r.get("ok") and r["epochs_to_1"] >= 0]
        e1s = f"{statistics.median(e1):.0f}" if e1 else \
            f"> {statistics.median([r.get('epochs', 0) for r in rs]):.0f}"
        print(f"{label:44s} {c5:>26s} {c1:>26s} {e1s:>12s}")
    # one epoch
    print(f"\n{'one epoch (ms, wall / CPU)':44s} {'ours':>24s} {'torch float64':>24s} "
          f"{'torch float32':>24s}")
    for ok_, tk, name in (("rprop_full_batch", "full", "full batch (ours: iRprop+)"),
                          ("adam_minibatch", "mini", "Adam batch 32")):
        cells = []
        for src, key in ((ours, ok_), (torch, f"float64_{tk}"), (torch, f"float32_{tk}")):
            w = [s["epoch_seconds"].get(key) for s in src]
            c = [s["epoch_cpu_seconds"].get(key) for s in src]
            if any(x is None for x in w):
                cells.append("-")
                continue
            cells.append(f"{statistics.median(w) * 1e3:.1f} / {statistics.median(c) * 1e3:.1f}")
            side = "ours" if src is ours else "torch_" + key.split("_")[0]
            summary[f"epoch_ms_{side}_{tk}"] = statistics.median(w) * 1e3
        print(f"{name:44s} {cells[0]:>24s} {cells[1]:>24s} {cells[2]:>24s}")
    for key, _ in KEYS:
        r = summary.get(f"speedup_to_{key}")
        if r is not None:
            print(f"speed-up at MSE < {key}: {r:.2f}x (goal >= 2x: "
                  f"{'met' if r >= 2 else 'NOT met'})")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
