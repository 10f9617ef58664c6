#!/usr/bin/env python3
"""The fault suite: every fault of configs/faults/*.toml on a base experiment of configs/faults/base/,
one run each, and a table of what the rig's watchdog, fallback and handover made of it.

  ./amb faults [--rig beam|rotor|all] [--only GLOB] [--out DIR] [--distributed] [--json FILE]
               [--overlay FILE]...

Each fault file is an overlay (a partial experiment file) merged onto the base with --overlay. Lockstep
runs go through amb-sim by default (bit-identical to the four processes by contract; --distributed runs
amb-run instead). Per fault the table gives: the watchdog's detection delay in samples (the largest over
its episodes), the time on the fallback, the time from the fault's end to the shore's being back in
control, touchdowns after lift-off, the peak displacement of the judged windows as a fraction of the
clearance, commands the coils got that were not finite or beyond the amplifier range (must be 0), the log
gaps and those no event explains, and a verdict against the suite's criteria:

  - the watchdog fires within 3 samples of the age passing its threshold, every time, and never in the
    clean run or under 1 % loss (a fault shorter than the threshold is no trip);
  - the shore is back in control within 100 ms of each fault's end;
  - no touchdown after lift-off and a peak below 30 % of the clearance;
  - no bad command reaches the coils and no log gap is unexplained.

Exit status 0 when every row passes, 1 otherwise, 2 for bad arguments.
"""
import argparse
import fnmatch
import json
import math
import os
import subprocess
import sys
import time
import tomllib

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FAULTS = os.path.join(ROOT, "configs", "faults")
MAX_DETECTION_STEPS = 3
MAX_BACK_IN_CONTROL_S = 0.1
MAX_PEAK_FRACTION = 0.3
NO_TRIP = {"clean", "loss_bernoulli_1pct"}


def binary(build, name):
    path = os.path.join(build, "bin", name)
    if not os.path.exists(path):
        sys.exit(f"amb faults: {path} not found (build first: ./amb build)")
    return path


def truth_checks(log_h5, lift_off_s, limit_V):
    """Touchdowns after lift-off and commands the coils got that no amplifier should see."""
    with h5py.File(log_h5, "r") as f:
        t = f["truth"]
        time_s = t["time_s"][:]
        touch = t["touchdown_events"][:].astype(np.int64)
        u = t["applied_command_V"][:]
        n = int(t["channel_count"][0]) if len(t) else 0
    after = time_s >= lift_off_s
    touchdowns = int(touch[-1] - touch[after][0]) if after.any() else 0
    u = u[:, :n]
    bad = int(np.count_nonzero(~np.isfinite(u).all(axis=1) | (np.abs(np.nan_to_num(u, nan=1e300)) > limit_V * (1 + 1e-12)).any(axis=1)))
    return touchdowns, bad


def gaps(summary):
    """Log gaps of the streams, and the samples missing that no event explains (the monitor counts the
    shore's streams' misses against the uplink's dropped LinkSampleEvents; the rig's streams must miss
    nothing). In realtime the control path is best effort by design and the monitor judges the log on its
    truth stream alone (the streams' "judged"): the link's faults drop control-path samples there, which
    are gaps but not losses of the log."""
    s = [v for v in summary["streams"].values() if isinstance(v, dict) and "expected" in v]
    total = sum(v.get("gaps", 0) for v in s)
    unexplained = sum(v.get("missing", 0) - v.get("explained", 0) for v in s if v.get("judged", True))
    return total, unexplained


def run_one(args, build, rig, fault_file, out_dir):
    base = os.path.join(FAULTS, "base", rig + ".toml")
    name = os.path.splitext(os.path.basename(fault_file))[0]
    run_dir = os.path.join(out_dir, rig, name)
    tool = "amb-run" if args.distributed else "amb-sim"
    cmd = [binary(build, tool), base, "--overlay", fault_file, "--out", run_dir]
    for extra in args.overlay:
        cmd += ["--overlay", extra]
    if not args.distributed:
        cmd.append("--no-plots")
    t0 = time.monotonic()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    with open(os.path.join(out_dir, rig, name + ".log"), "w") as f:
        f.write(p.stdout)
    summary_file = os.path.join(run_dir, "summary.json")
    if not os.path.exists(summary_file):
        return {"rig": rig, "fault": name, "ok": False, "why": [f"{tool} exited {p.returncode}, no summary"],
                "wall_s": wall}
    summary = json.load(open(summary_file))
    sf = summary.get("safety") or {}
    episodes = sf.get("episodes", [])
    judged = [w for w in summary["windows"] if w.get("judged", True)]
    lift_off_s = min((w["t0_s"] for w in judged), default=0.0)
    limit_V = rig_command_limit(run_dir)
    touchdowns, bad = truth_checks(os.path.join(run_dir, "log.h5"), lift_off_s, limit_V)
    g, unexplained = gaps(summary)
    detection = [e["detection_delay_steps"] for e in episodes if e["detection_delay_steps"] is not None]
    # An episode whose fault had not ended 100 ms before the run did cannot be judged for the handover.
    ts = 1.0 / summary["sample_rate_hz"]
    end_s = summary["duration_s"]
    judged_back = [e for e in episodes
                   if e["fault_end_step"] is not None and e["fault_end_step"] * ts <= end_s - MAX_BACK_IN_CONTROL_S]
    back = [e["back_in_control_s"] for e in judged_back]
    peak = max((w["radius_over_cmin"] for w in judged), default=float("nan"))
    row = {
        "rig": rig, "fault": name, "trips": sf.get("watchdog_trips", 0),
        "detection_steps": max(detection) if detection else None,
        "fallback_s": sf.get("time_on_fallback_s", 0.0),
        "back_in_control_s": None if not back or any(b is None for b in back) else max(back),
        "touchdowns": touchdowns, "peak_over_cmin": peak, "bad_commands_applied": bad,
        "log_gaps": g, "unexplained_gaps": unexplained, "final_mode": sf.get("final_mode"),
        "wall_s": wall, "run_dir": run_dir,
    }
    why = []
    if name in NO_TRIP and row["trips"] != 0:
        why.append(f"{row['trips']} watchdog trips in a run that must have none")
    # The watchdog trips whenever the age passes its threshold (an episode) and never otherwise: every
    # episode must have its trip (the fallback on).
    untripped = sum(1 for e in episodes if e["trip_step"] is None)
    if sf.get("fallback_enabled") and untripped:
        why.append(f"{untripped} episodes past the threshold without a trip")
    if detection and max(detection) > MAX_DETECTION_STEPS:
        why.append(f"detected {max(detection)} samples after the threshold")
    if sf.get("fallback_enabled") and back and row["back_in_control_s"] is None:
        why.append("the shore never got control back")
    elif row["back_in_control_s"] is not None and row["back_in_control_s"] > MAX_BACK_IN_CONTROL_S:
        why.append(f"shore back in control {row['back_in_control_s']:.3f} s after the fault")
    if touchdowns:
        why.append(f"{touchdowns} touchdowns after lift-off")
    if not (peak < MAX_PEAK_FRACTION):
        why.append(f"peak {peak:.3f} of the clearance")
    if bad:
        why.append(f"{bad} steps with a non-finite or out-of-range command at the coils")
    if unexplained:
        why.append(f"{unexplained} unexplained log gaps")
    row["ok"] = not why
    row["why"] = why
    return row


def rig_command_limit(run_dir):
    """The amplifier range from the run's rig file (the rig's description default: 10 V)."""
    cfg = tomllib.load(open(os.path.join(run_dir, "config.resolved.toml"), "rb"))
    rig_file = cfg["rig_file"]
    rig = tomllib.load(open(rig_file, "rb"))
    if "amplifier" in rig and "command_limit_V" in rig["amplifier"]:
        return float(rig["amplifier"]["command_limit_V"])
    return 10.0


def fmt(v, f="{:.3g}"):
    if v is None:
        return "-"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    return f.format(v) if isinstance(v, float) else str(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rig", default="beam", choices=["beam", "rotor", "all"])
    ap.add_argument("--only", default="*", help="glob over the fault names (default: every fault)")
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "faults"))
    ap.add_argument("--build", default=os.environ.get("AMB_BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--distributed", action="store_true", help="four processes (amb-run) instead of amb-sim")
    ap.add_argument("--json", help="write the rows as JSON")
    ap.add_argument("--overlay", action="append", default=[],
                    help="another partial experiment file merged after each fault (e.g. [safety] fallback = false)")
    args = ap.parse_args()
    faults = sorted(f for f in os.listdir(FAULTS) if f.endswith(".toml")
                    and fnmatch.fnmatch(os.path.splitext(f)[0], args.only))
    if not faults:
        print(f"amb faults: no fault matches --only {args.only!r}", file=sys.stderr)
        return 2
    rigs = ["beam", "rotor"] if args.rig == "all" else [args.rig]
    rows = []
    for rig in rigs:
        os.makedirs(os.path.join(args.out, rig), exist_ok=True)
        for f in faults:
            rows.append(run_one(args, args.build, rig, os.path.join(FAULTS, f), args.out))
            r = rows[-1]
            print(f"  {rig} {r['fault']}: {'ok' if r['ok'] else 'FAILED: ' + '; '.join(r['why'])} ({r['wall_s']:.1f} s)",
                  flush=True)
    head = ("| rig | fault | trips | detection (samples) | on fallback (s) | back in control (s) | touchdowns | "
            "peak / Cmin | bad commands at the coils | log gaps (unexplained) | verdict |")
    print("\n" + head)
    print("|---" * (head.count("|") - 1) + "|")
    for r in rows:
        if "trips" not in r:
            print(f"| {r['rig']} | {r['fault']} | - | - | - | - | - | - | - | - | FAILED: {'; '.join(r['why'])} |")
            continue
        print(f"| {r['rig']} | {r['fault']} | {r['trips']} | {fmt(r['detection_steps'])} | "
              f"{fmt(r['fallback_s'], '{:.4f}')} | {fmt(r['back_in_control_s'], '{:.4f}')} | {r['touchdowns']} | "
              f"{fmt(r['peak_over_cmin'], '{:.4f}')} | {r['bad_commands_applied']} | {r['log_gaps']} "
              f"({r['unexplained_gaps']}) | {'ok' if r['ok'] else 'FAILED: ' + '; '.join(r['why'])} |")
    if args.json:
        json.dump(rows, open(args.json, "w"), indent=1)
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
