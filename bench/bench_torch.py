#!/usr/bin/python3
"""Times the PyTorch twins of EPC-VK's networks (bench/twin_nets.py) and PyTorch's conv2d on
the shapes of epc-bench's conv cases, on the CPU, and writes JSON.

  /usr/bin/python3 bench/bench_torch.py [--quick] [--epc-bench build/apps/epc-bench] [--out FILE]

Cases and names follow epc-bench (apps/bench/nets_bench.cpp, apps/bench/conv_bench.cpp):
  net/<depth|motion|flow>_<fwd|fwd_bwd>/<small_384x128_b4|paper_832x256_b4>
    small: width 0.25 at 384x128, paper: width 1 at 832x256, batch 4, random inputs in [-1, 1];
    batch norm in training mode (batch statistics) as nets_bench.cpp records them;
    fwd: forward under no_grad and the mean of the finest output (depth[0], mask[0], full flow);
    fwd_bwd: the same with autograd, then the backward of that mean (parameter gradients).
    Median wall time of the repetitions after a warm-up; peak RSS of the process that ran the
    case (each case runs in a fresh process; base_rss_MiB is its RSS before building the net).
  conv2d_<fwd|bwd_data|bwd_weight>/3x3_<64-64|32-32>/4x128x416
    3x3 convolution, stride 1, padding 1, with bias, on a 4xCx128x416 input: forward (with bias),
    backward data (input gradient only), backward weight (weight gradient only), as
    aten::convolution_backward computes them for autograd; GFLOP/s = 2*N*OC*OH*OW*C*KH*KW / time.

Parameter check: the twins' parameter totals are in the output for every case; with
--epc-bench the script also runs `epc-bench --describe NET` and compares every layer's name,
output shape and parameter count (832x256, batch 1, width 1) with the twin's: a mismatch is an
error (exit status 1, no timing). bench/compare.py checks the totals at both sizes against the
params_M of epc-bench's JSON.
"""
import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no bench/__pycache__ in the work tree
sys.path.insert(0, HERE)

SIZES = {  # nets_bench.cpp kSmall, kPaper
    "small": {"width": 0.25, "h": 128, "w": 384, "batch": 4, "label": "small_384x128_b4"},
    "paper": {"width": 1.0, "h": 256, "w": 832, "batch": 4, "label": "paper_832x256_b4"},
}
NETS = ("depth", "motion", "flow")
CONVS = ((64, "3x3_64-64/4x128x416"), (32, "3x3_32-32/4x128x416"))  # conv_bench.cpp kCases


def nproc():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def rss_mib(field="VmRSS"):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def peak_rss_mib():
    # VmHWM: the peak RSS of this process's address space. (ru_maxrss would carry the parent's
    # peak over fork + exec.)
    return rss_mib("VmHWM")


def blas_library():
    """The BLAS PyTorch loaded (Debian's torch takes whatever libblas.so.3 resolves to: the
    netlib reference BLAS unless an optimised one is installed or put on LD_LIBRARY_PATH); it
    matters for the ops that PyTorch 1.13 runs through gemm on the CPU (transposed convs)."""
    libs = set()
    with open("/proc/self/maps") as f:
        for line in f:
            path = line.split()[-1] if len(line.split()) >= 6 else ""
            if re.search(r"lib(open)?blas", os.path.basename(path)):
                libs.add(os.path.realpath(path))
    return sorted(libs)


def time_it(step, warmup, reps, min_time):
    """Per repetition, as many steps as fill min_time seconds (at least one), timed together:
    the mean step of a repetition, as epc-bench's replays of MinTime(0.5). Single steps of the
    small networks swung by 2x within one run on a shared machine."""
    for _ in range(warmup):
        step()
    wall, cpu, counts = [], [], []
    for _ in range(reps):
        c0, t0 = time.process_time(), time.perf_counter()
        n = 0
        while True:
            step()
            n += 1
            if time.perf_counter() - t0 >= min_time:
                break
        wall.append((time.perf_counter() - t0) * 1e3 / n)
        cpu.append((time.process_time() - c0) * 1e3 / n)
        counts.append(n)
    return {"median_ms": statistics.median(wall), "times_ms": [round(t, 3) for t in wall],
            "cpu_ms": statistics.median(cpu), "warmup": warmup, "repetitions": reps, "steps_per_repetition": counts}


# ----------------------------------------------------------------------------- workers (one process per case)

def worker_net(spec):
    import torch
    import twin_nets as T
    torch.set_num_threads(spec["threads"])
    base = rss_mib()
    s = SIZES[spec["size"]]
    torch.manual_seed(1)
    model = T.build(spec["net"], s["width"], s["h"], s["w"]).train()
    xs = T.inputs(spec["net"], s["batch"], s["h"], s["w"])
    params = list(model.parameters())

    if spec["mode"] == "fwd":
        def step():
            with torch.no_grad():
                T.run(model, spec["net"], xs).mean().item()
    else:
        def step():
            for p in params:
                p.grad = None
            loss = T.run(model, spec["net"], xs).mean()
            loss.backward()
    r = time_it(step, spec["warmup"], spec["reps"], spec["min_time"])
    r.update({"name": f"net/{spec['net']}_{spec['mode']}/{s['label']}", "net": spec["net"], "size": spec["size"],
              "mode": spec["mode"], "params": T.param_count(model), "base_rss_MiB": base,
              "peak_rss_MiB": peak_rss_mib()})
    return r


def worker_convs(spec):
    import torch
    import torch.nn.functional as F
    torch.set_num_threads(spec["threads"])
    g = torch.Generator().manual_seed(1)
    out = []
    for c, label in CONVS:
        n, h, w, k = 4, 128, 416, 3
        x = torch.rand(n, c, h, w, generator=g) * 2 - 1
        wt = torch.rand(c, c, k, k, generator=g) * 2 - 1
        b = torch.rand(c, generator=g) * 2 - 1
        dy = torch.rand(n, c, h, w, generator=g) * 2 - 1  # stride 1, padding 1: OH x OW = H x W
        flops = 2.0 * n * c * h * w * c * k * k
        conv_bwd = torch.ops.aten.convolution_backward

        def fwd():
            F.conv2d(x, wt, b, stride=1, padding=1)

        def bwd_data():
            conv_bwd(dy, x, wt, None, [1, 1], [1, 1], [1, 1], False, [0, 0], 1, [True, False, False])

        def bwd_weight():
            conv_bwd(dy, x, wt, None, [1, 1], [1, 1], [1, 1], False, [0, 0], 1, [False, True, False])

        with torch.no_grad():
            for prefix, fn in (("conv2d_fwd/", fwd), ("conv2d_bwd_data/", bwd_data),
                               ("conv2d_bwd_weight/", bwd_weight)):
                r = time_it(fn, spec["warmup"], spec["reps"], spec["min_time"])
                r.update({"name": prefix + label, "flops": flops, "gflops": flops * 1e-9 / (r["median_ms"] * 1e-3)})
                out.append(r)
    return out


def run_worker(spec):
    """Runs one case in a fresh interpreter (so that its peak RSS is its own) and returns its JSON."""
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--worker", json.dumps(spec)],
                       stdout=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"worker {spec} failed with status {p.returncode}")
    return json.loads(p.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- parameter / layer check

def parse_describe(text, net):
    rows, total = [], None
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0].startswith(net + ".") and "[" in line:
            shape = tuple(int(v) for v in line[line.index("[") + 1:line.index("]")].split(","))
            rows.append((parts[0], shape, int(parts[-1])))
        elif parts[0] == "total" and len(parts) == 2:
            total = int(parts[1])
    return rows, total


def check_layers(epc_bench, threads):
    """Twin vs `epc-bench --describe NET` (832x256, batch 1, width 1): every layer's name,
    output shape and parameters, and the total. Returns (ok, report)."""
    import torch
    import twin_nets as T
    torch.set_num_threads(threads)
    report, ok = {}, True
    for net in NETS:
        p = subprocess.run([epc_bench, "--describe", net], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if p.returncode != 0:
            raise RuntimeError(f"{epc_bench} --describe {net} failed:\n{p.stdout}")
        rows, total = parse_describe(p.stdout, net)
        model = T.build(net, 1.0, 256, 832).train()
        trace = []
        with torch.no_grad():
            T.run(model, net, T.inputs(net, 1, 256, 832), trace)
        twin_total = T.param_count(model)
        diffs = [f"{i}: EPC {a} twin {b}" for i, (a, b) in enumerate(zip(rows, trace)) if a != b]
        if len(rows) != len(trace):
            diffs.append(f"EPC has {len(rows)} layers, the twin {len(trace)}")
        match = not diffs and total == twin_total
        ok &= match
        report[net] = {"epc_params": total, "twin_params": twin_total, "layers": len(rows), "match": match,
                       "differences": diffs[:20]}
        print(f"param check {net:6s} 832x256 width 1: EPC {total} twin {twin_total}, {len(rows)} layers "
              f"(name, output shape, params): {'match' if match else 'MISMATCH'}", file=sys.stderr)
        for d in diffs[:20]:
            print("  " + d, file=sys.stderr)
    return ok, report


# ----------------------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small size and convs only")
    ap.add_argument("--nets", default=",".join(NETS), help="comma-separated subset of depth,motion,flow")
    ap.add_argument("--sizes", default=None, help="comma-separated subset of small,paper (default: both; --quick: small)")
    ap.add_argument("--no-convs", action="store_true", help="skip the conv2d cases")
    ap.add_argument("--threads", type=int, default=nproc(), help="torch.set_num_threads (default: nproc)")
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--reps-small", type=int, default=5, help="repetitions per small-size case")
    ap.add_argument("--reps-paper", type=int, default=2, help="repetitions per paper-size case")
    ap.add_argument("--reps-conv", type=int, default=5, help="repetitions per conv case")
    ap.add_argument("--min-time", type=float, default=0.5, help="seconds of steps per repetition (at least one step)")
    ap.add_argument("--epc-bench", default=None, help="epc-bench binary: check the twins layer by layer first")
    ap.add_argument("--out", default=None, help="write the JSON here (default: stdout)")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()

    if args.worker:
        spec = json.loads(args.worker)
        r = worker_convs(spec) if spec["kind"] == "convs" else worker_net(spec)
        print(json.dumps(r))
        return 0

    import torch
    import twin_nets as T
    sizes = args.sizes.split(",") if args.sizes else (["small"] if args.quick else ["small", "paper"])
    nets = args.nets.split(",")
    for s in sizes:
        if s not in SIZES:
            ap.error(f"unknown size {s}")
    for n in nets:
        if n not in NETS:
            ap.error(f"unknown net {n}")

    result = {
        "torch": {"version": torch.__version__, "threads": args.threads, "mkldnn": torch.backends.mkldnn.is_available(),
                  "python": sys.executable, "python_version": platform.python_version(),
                  "blas": blas_library()},
        "machine": {"nproc": nproc(), "cpu": cpu_model()},
        "params": {},
        "nets": [],
        "convs": [],
    }
    t_start = time.perf_counter()
    # Parameter totals of the twins at every size (compare.py checks them against EPC's params_M).
    for net in NETS:
        for size, s in SIZES.items():
            result["params"][f"{net}/{s['label']}"] = T.param_count(T.build(net, s["width"], s["h"], s["w"]))
    if args.epc_bench:
        ok, report = check_layers(args.epc_bench, args.threads)
        result["layer_check"] = report
        if not ok:
            print("bench_torch: the twin does not match the C++ networks (see above)", file=sys.stderr)
            return 1

    if not args.no_convs:
        spec = {"kind": "convs", "threads": args.threads, "warmup": args.warmup, "reps": args.reps_conv,
                "min_time": args.min_time}
        result["convs"] = run_worker(spec)
        for r in result["convs"]:
            print(f"{r['name']:36s} {r['median_ms']:9.1f} ms {r['gflops']:7.1f} GFLOP/s", file=sys.stderr)
    for size in sizes:
        for net in nets:
            for mode in ("fwd", "fwd_bwd"):
                reps = args.reps_small if size == "small" else args.reps_paper
                spec = {"kind": "net", "net": net, "size": size, "mode": mode, "threads": args.threads,
                        "warmup": args.warmup, "reps": reps, "min_time": args.min_time}
                r = run_worker(spec)
                result["nets"].append(r)
                print(f"{r['name']:36s} {r['median_ms']:9.1f} ms  peak RSS {r['peak_rss_MiB']:7.0f} MiB "
                      f"(base {r['base_rss_MiB']:.0f})  params {r['params']}", file=sys.stderr)
    result["total_s"] = time.perf_counter() - t_start

    text = json.dumps(result, indent=2)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    return 0


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return re.sub(r"\s+", " ", line.split(":", 1)[1]).strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    sys.exit(main())
