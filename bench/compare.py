#!/usr/bin/python3
"""Joins an epc-bench JSON (`epc-bench --json FILE`) and a bench_torch.py JSON into markdown
tables and one combined JSON, and checks that the PyTorch twins have the parameter counts of
the C++ networks (epc-bench's params_M, printed with 3 significant digits) for every network
case both ran: a mismatch is an error (exit status 1).

  /usr/bin/python3 bench/compare.py --epc epc.json --torch torch.json [--out combined.json]
"""
import argparse
import json
import re
import sys

PROBE = "probe/fma_peak_registers"
NET_RE = re.compile(r"^net/(depth|motion|flow)_(fwd|fwd_bwd)/(\w+)$")


def clean_name(name):
    """Google Benchmark appends /min_time:.../repeats:... to names run with those settings."""
    return re.sub(r"/(min_time|repeats|iterations|real_time|manual_time)(:[^/]*)?", "", name)


def counters(other):
    out = {}
    for tok in (other or "").split():
        if "=" in tok:
            k, v = tok.split("=", 1)
            out[k] = v
    return out


def fmt_ms(ms):
    if ms is None:
        return "-"
    return f"{ms:.0f}" if ms >= 100 else f"{ms:.1f}"


def ratio(torch_ms, epc_ms):
    if torch_ms is None or epc_ms is None or epc_ms <= 0:
        return "-"
    return f"{torch_ms / epc_ms:.2f}x"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--epc", required=True, help="epc-bench --json output")
    ap.add_argument("--torch", required=True, help="bench/bench_torch.py output")
    ap.add_argument("--out", default=None, help="write the combined JSON here")
    args = ap.parse_args()
    with open(args.epc) as f:
        epc = json.load(f)
    with open(args.torch) as f:
        tor = json.load(f)

    e = {}
    for b in epc.get("benchmarks", []):
        e[clean_name(b["name"])] = b
    t_nets = {r["name"]: r for r in tor.get("nets", [])}
    t_convs = {r["name"]: r for r in tor.get("convs", [])}
    twin_params = tor.get("params", {})

    # --- parameter check: every net case of the EPC run against the twin's total at that size.
    errors, checks = [], []
    for name, b in e.items():
        m = NET_RE.match(name)
        if not m:
            continue
        net, _, size = m.groups()
        c = counters(b.get("other"))
        twin = twin_params.get(f"{net}/{size}")
        if "params_M" not in c or twin is None:
            errors.append(f"{name}: no parameter count to compare (EPC {c.get('params_M')}, twin {twin})")
            continue
        twin_m = f"{twin * 1e-6:.3g}"
        ok = float(twin_m) == float(c["params_M"])
        checks.append({"case": name, "epc_params_M": float(c["params_M"]), "twin_params": twin, "match": ok})
        if not ok:
            errors.append(f"{name}: EPC params_M={c['params_M']}, twin {twin} ({twin_m} M)")
    layer_check = tor.get("layer_check")

    probe = e.get(PROBE, {}).get("gflops")

    # --- network table
    net_rows = []
    sizes = []
    for name in list(e) + list(t_nets):
        m = NET_RE.match(name)
        if m and (m.group(1), m.group(3)) not in sizes:
            sizes.append((m.group(1), m.group(3)))
    order = {"depth": 0, "motion": 1, "flow": 2}
    sizes.sort(key=lambda ns: (0 if ns[1].startswith("small") else 1, order[ns[0]]))
    for net, size in sizes:
        row = {"net": net, "size": size}
        for mode in ("fwd", "fwd_bwd"):
            name = f"net/{net}_{mode}/{size}"
            eb, tb = e.get(name), t_nets.get(name)
            row[mode] = {
                "epc_ms": eb["median_ms"] if eb else None,
                "torch_ms": tb["median_ms"] if tb else None,
                "epc_peak_MiB": float(counters(eb.get("other")).get("peak_MiB", "nan")) if eb else None,
                "torch_peak_rss_MiB": tb["peak_rss_MiB"] if tb else None,
                "torch_base_rss_MiB": tb["base_rss_MiB"] if tb else None,
            }
            r = row[mode]
            r["ratio_torch_over_epc"] = (r["torch_ms"] / r["epc_ms"]) if r["epc_ms"] and r["torch_ms"] else None
        net_rows.append(row)

    # --- conv table
    conv_rows = []
    names = [n for n in e if n.startswith("conv2d_")] + [n for n in t_convs if n not in e]
    for name in names:
        eb, tb = e.get(name), t_convs.get(name)
        conv_rows.append({
            "case": name,
            "epc_gflops": eb["gflops"] if eb else None,
            "epc_kernel": eb.get("label") if eb else None,
            "epc_pct_of_probe": (100.0 * eb["gflops"] / probe) if eb and probe else None,
            "torch_gflops": tb["gflops"] if tb else None,
        })

    # --- print
    dev = epc.get("device", {})
    th = tor.get("torch", {})
    print(f"EPC-VK on {dev.get('name', '?')} (kernels {dev.get('kernel_variant', '?')}); "
          f"PyTorch {th.get('version', '?')} on the CPU, {th.get('threads', '?')} threads, "
          f"BLAS {', '.join(th.get('blas', [])) or '?'}")
    print(f"FMA probe ({PROBE}): {probe:.1f} GFLOP/s" if probe else f"FMA probe: not in the EPC run")
    print()
    print("Median wall time per step, ms. Ratio = PyTorch time / EPC time (> 1: EPC-VK is faster).")
    print()
    print("| net | size | EPC fwd / PyTorch fwd, ms (ratio PyTorch/EPC) | EPC fwd+bwd / PyTorch fwd+bwd, ms (ratio) |")
    print("|---|---|---|---|")
    for r in net_rows:
        cells = []
        for mode in ("fwd", "fwd_bwd"):
            x = r[mode]
            cells.append(f"{fmt_ms(x['epc_ms'])} / {fmt_ms(x['torch_ms'])} ({ratio(x['torch_ms'], x['epc_ms'])})")
        print(f"| {r['net']} | {r['size']} | {cells[0]} | {cells[1]} |")
    print()
    print("Peak memory, MiB: EPC-VK = peak of its device allocations during the case (parameters included); "
          "PyTorch = peak RSS of the process that ran the case, and in brackets that minus its RSS before "
          "the network was built (after `import torch`).")
    print()
    print("| net | size | EPC fwd | PyTorch fwd | EPC fwd+bwd | PyTorch fwd+bwd |")
    print("|---|---|---|---|---|---|")

    def mem(x, key):
        v = x.get(key)
        return "-" if v is None else f"{v:.0f}"

    def tmem(x):
        p, b = x.get("torch_peak_rss_MiB"), x.get("torch_base_rss_MiB")
        return "-" if p is None else f"{p:.0f} ({p - b:.0f})"

    for r in net_rows:
        print(f"| {r['net']} | {r['size']} | {mem(r['fwd'], 'epc_peak_MiB')} | {tmem(r['fwd'])} | "
              f"{mem(r['fwd_bwd'], 'epc_peak_MiB')} | {tmem(r['fwd_bwd'])} |")
    print()
    print("conv2d 3x3, stride 1, padding 1, batch 4; GFLOP/s = 2*N*OC*OH*OW*C*KH*KW / median time.")
    print()
    print("| case | EPC GFLOP/s | EPC % of FMA probe | PyTorch GFLOP/s | PyTorch / EPC |")
    print("|---|---|---|---|---|")
    for r in conv_rows:
        eg, tg, pct = r["epc_gflops"], r["torch_gflops"], r["epc_pct_of_probe"]
        print(f"| {r['case']} | {'-' if eg is None else f'{eg:.1f}'} | {'-' if pct is None else f'{pct:.0f}%'} | "
              f"{'-' if tg is None else f'{tg:.1f}'} | {'-' if not (eg and tg) else f'{tg / eg:.2f}x'} |")
    print()
    n_ok = sum(c["match"] for c in checks)
    print(f"Parameter check (twin vs EPC params_M, 3 significant digits): {n_ok}/{len(checks)} cases match"
          + ("" if not errors else "; MISMATCH"))
    if layer_check:
        for net, c in layer_check.items():
            print(f"  layer check {net}: EPC {c['epc_params']} twin {c['twin_params']} parameters, "
                  f"{c['layers']} layers (name, output shape, params): {'match' if c['match'] else 'MISMATCH'}")
    for err in errors:
        print("  error: " + err, file=sys.stderr)

    if args.out:
        combined = {"epc": epc, "torch": tor,
                    "comparison": {"fma_probe_gflops": probe, "nets": net_rows, "convs": conv_rows,
                                   "param_check": {"cases": checks, "errors": errors, "layers": layer_check}}}
        with open(args.out, "w") as f:
            json.dump(combined, f, indent=2)
            f.write("\n")
    if layer_check and not all(c["match"] for c in layer_check.values()):
        errors.append("layer check failed")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
