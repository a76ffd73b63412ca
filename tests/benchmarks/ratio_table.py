#!/usr/bin/env python3
"""Ratio table for bench_contact: our full contact against its peers, with targets.

Reads the JSON that Google Benchmark writes (--benchmark_format=json on stdout, or
--benchmark_out=FILE) and prints Markdown: one row per target (ours / peer, pass or fail),
then every benchmark's median.

With repetitions (--benchmark_repetitions=N) the "median" aggregate is used; without
aggregates, the median of the repetitions found in the file. Given several files (runs at
different times on a noisy machine), each benchmark's time is the median of its per-file
medians and each ratio the median of the per-file ratios (ours and peer from the same run).
Times are per call, in ns.

    bench_contact --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \\
                  --benchmark_out=bench.json
    python3 tests/benchmarks/ratio_table.py bench.json [more.json ...] [--metric real_time]
                                            [--strict]

Standard library only.
"""

import argparse
import json
import statistics
import sys

# (label, ours, peer, target ratio: ours / peer must be at most this)
TARGETS = [
    ("3D box-box full contact vs Bullet box-box",
     "BM_Overlap3D/box_box", "BM_BulletBoxBox", 1.0),
    ("3D hull8 full contact vs Bullet GJK-EPA",
     "BM_Overlap3D/hull8", "BM_BulletGjkEpa/hull8", 0.25),
    ("3D hull20 full contact vs Bullet GJK-EPA + clipping",
     "BM_Overlap3D/hull20", "BM_BulletGjkEpaClip/hull20", 0.2),
    ("2D square full contact vs Box2D",
     "BM_Overlap2D/square", "BM_Box2D/square", 1.5),
    ("3D separated early-out vs our overlapping box-box",
     "BM_Overlap3D/box_box/separated_aabb_overlap", "BM_Overlap3D/box_box", 0.3),
]

# Further comparisons, printed without a target.
INFO = [
    ("box-box pen1 vs Bullet box-box pen1", "BM_Overlap3D/box_box/pen1", "BM_BulletBoxBox/pen1"),
    ("box-box vs libccd MPR", "BM_Overlap3D/box_box", "BM_LibccdMPR/box_box"),
    ("box-box vs FCL", "BM_Overlap3D/box_box", "BM_FCL/box_box"),
    ("hull8 vs libccd MPR", "BM_Overlap3D/hull8", "BM_LibccdMPR/hull8"),
    ("hull8 vs Bullet GJK-EPA + clipping", "BM_Overlap3D/hull8", "BM_BulletGjkEpaClip/hull8"),
    ("hull20 vs Bullet GJK-EPA", "BM_Overlap3D/hull20", "BM_BulletGjkEpa/hull20"),
    ("2D poly8 vs Box2D", "BM_Overlap2D/poly8", "BM_Box2D/poly8"),
    ("separated box-box: ours vs Bullet box-box",
     "BM_Overlap3D/box_box/separated_aabb_overlap", "BM_BulletBoxBox/separated_aabb_overlap"),
    ("Bullet box-box separated / overlapping",
     "BM_BulletBoxBox/separated_aabb_overlap", "BM_BulletBoxBox"),
    ("2D separated early-out vs our overlapping square",
     "BM_Overlap2D/square/separated_aabb_overlap", "BM_Overlap2D/square"),
    ("hull8 separated early-out vs our overlapping hull8",
     "BM_Overlap3D/hull8/separated_aabb_overlap", "BM_Overlap3D/hull8"),
    ("hull20 separated early-out vs our overlapping hull20",
     "BM_Overlap3D/hull20/separated_aabb_overlap", "BM_Overlap3D/hull20"),
    # Cost against size (ours only): doubling the sides of a cylinder, and a 200-point hull.
    ("cylinder n32 vs n16", "BM_Overlap3D/cylinder_n32", "BM_Overlap3D/cylinder_n16"),
    ("cylinder n64 vs n32", "BM_Overlap3D/cylinder_n64", "BM_Overlap3D/cylinder_n32"),
    ("hull200 vs hull20", "BM_Overlap3D/hull200", "BM_Overlap3D/hull20"),
]

TO_NS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}


def load(path):
    if path == "-":
        return json.load(sys.stdin)
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def medians(doc, metric):
    """run name -> (median time in ns, coefficient of variation or None)."""
    agg = {}
    reps = {}
    cvs = {}
    for b in doc.get("benchmarks", []):
        if b.get("error_occurred"):
            continue
        name = b.get("run_name") or b["name"]
        scale = TO_NS.get(b.get("time_unit", "ns"), 1.0)
        if b.get("run_type") == "aggregate":
            kind = b.get("aggregate_name")
            if kind == "median":
                agg[name] = b[metric] * scale
            elif kind == "cv":
                # cv is reported as a fraction, without a time unit
                cvs[name] = b[metric]
        else:
            reps.setdefault(name, []).append(b[metric] * scale)
    out = {}
    for name, values in reps.items():
        out[name] = (statistics.median(values), None)
    for name, value in agg.items():
        out[name] = (value, cvs.get(name))
    return out


def fmt_ns(v):
    return "n/a" if v is None else (f"{v:.1f}" if v < 100 else f"{v:.0f}")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", nargs="+", help="benchmark JSON file(s), or - for stdin")
    ap.add_argument("--metric", choices=["cpu_time", "real_time"], default="cpu_time",
                    help="which time to compare (default: cpu_time)")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a target fails")
    args = ap.parse_args(argv)

    docs = [load(p) for p in args.json]
    per_file = [medians(d, args.metric) for d in docs]
    med = {}
    for name in sorted({n for m in per_file for n in m}):
        values = [m[name][0] for m in per_file if name in m]
        cvs = [m[name][1] for m in per_file if name in m and m[name][1] is not None]
        med[name] = (statistics.median(values), max(cvs) if cvs else None)
    doc = docs[-1]

    def t(name):
        return med.get(name, (None, None))[0]

    def ratio_of(a_name, b_name):
        """Median over the runs holding both of the paired ratio a / b."""
        rs = [m[a_name][0] / m[b_name][0] for m in per_file
              if a_name in m and b_name in m and m[b_name][0] > 0]
        return statistics.median(rs) if rs else None

    runs = f", median of {len(docs)} runs" if len(docs) > 1 else ""
    print(f"Targets (median {args.metric} per call, ns{runs}; ratio = ours / peer)\n")
    print("| comparison | ours | ns | peer | ns | ratio | target | result |")
    print("|---|---|---:|---|---:|---:|---:|---|")
    failed = 0
    for label, ours, peer, target in TARGETS:
        a, b = t(ours), t(peer)
        r = ratio_of(ours, peer)
        if r is None:
            ratio, result = "n/a", "missing"
            failed += 1
        else:
            ratio = f"{r:.3f}"
            ok = r <= target
            result = "pass" if ok else "FAIL"
            failed += 0 if ok else 1
        print(f"| {label} | `{ours}` | {fmt_ns(a)} | `{peer}` | {fmt_ns(b)} | {ratio} "
              f"| ≤ {target:g} | {result} |")

    print("\nOther comparisons (no target)\n")
    print("| comparison | ours | ns | peer | ns | ratio |")
    print("|---|---|---:|---|---:|---:|")
    for label, ours, peer in INFO:
        a, b = t(ours), t(peer)
        r = ratio_of(ours, peer)
        if r is None:
            continue
        print(f"| {label} | `{ours}` | {fmt_ns(a)} | `{peer}` | {fmt_ns(b)} | {r:.3f} |")

    runs = f", median of {len(docs)} runs" if len(docs) > 1 else ""
    print(f"\nAll benchmarks (median {args.metric}, ns{runs}; cv = largest over the runs)\n")
    print("| benchmark | ns | cv |")
    print("|---|---:|---:|")
    for name, (value, cv) in med.items():
        cvs = "" if cv is None else f"{100 * cv:.1f} %"
        print(f"| `{name}` | {fmt_ns(value)} | {cvs} |")

    ctx = doc.get("context", {})
    keys = [k for k in ctx if k.startswith("bullet_ext.")]
    if keys or "num_cpus" in ctx:
        print()
        if "num_cpus" in ctx:
            print(f"- host: {ctx.get('num_cpus')} CPUs at {ctx.get('mhz_per_cpu')} MHz, "
                  f"load {ctx.get('load_avg')}, library build {ctx.get('library_build_type')}")
        for k in keys:
            print(f"- {k[len('bullet_ext.'):]}: {ctx[k]}")

    return 1 if (args.strict and failed) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
