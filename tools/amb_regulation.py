#!/usr/bin/env python3
"""Unbalance compensation at constant speed (issue 16, dissertation 5.2 and chapter 6): every regulation
experiment of configs/experiments/ through amb-sim (lockstep), and the tables the README quotes.

  ./amb regulation [--out DIR] [--only GLOB] [--json FILE]

Table 1 is table 5.1 of the dissertation, simulated: per channel (DEX DEY NDEX NDEY) the pk-pk vibration
and the pk-pk control voltage, and their 1X, in the regulator_on window (settled, after the switch) of
rotor_regulation_{none,displacement,force}.toml, with the change against no regulation, beside the
dissertation's measured figures (its experiment, not a simulation). Table 2 is each regulation run's own
before / after: the regulated quantity's 1X and the control voltage's 1X in regulator_on over regulator_off
(the done-when figures: at most 10 % for the regulated quantity on every channel; for the force regulator
the 1X control voltage cut by at least 60 %). Every run is also checked for stability and for touchdowns
after its lift-off window.

Exit status 0 when every run meets its figures, 1 otherwise, 2 for bad arguments.
"""
import argparse
import fnmatch
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXPERIMENTS = os.path.join(ROOT, "configs", "experiments")
CHANNELS = ["DEX", "DEY", "NDEX", "NDEY"]

# Table 5.1 of the dissertation (its experiment on the rig): vibration in mm pk-pk, control voltage in V pk-pk.
DISSERTATION = {
    "none": {"vib": [0.0413, 0.0316, 0.0552, 0.0629], "ctl": [0.5779, 0.5826, 1.0874, 1.5233]},
    "displacement": {"vib": [0.0257, 0.0266, 0.0214, 0.0264], "ctl": [0.6644, 0.8082, 1.0462, 1.3011]},
    "force": {"vib": [0.0206, 0.0296, 0.0280, 0.0270], "ctl": [0.3411, 0.4492, 0.4016, 0.5126]},
}

# (experiment, regulated quantity of its done-when figure, or None for the baseline)
RUNS = [
    ("rotor_regulation_none", None),
    ("rotor_regulation_displacement", "vib_1x_m"),
    ("rotor_regulation_force", "force_1x_N"),
    ("rotor_regulation_displacement_8ts", "vib_1x_m"),
    ("rotor_regulation_force_8ts", "force_1x_N"),
    ("rotor_regulation_displacement_full_20ts", "vib_1x_m"),
    ("rotor_regulation_force_full_20ts", "force_1x_N"),
    ("rotor_regulation_force_off_speed", "force_1x_N"),
    ("beam_regulation_none_685rpm", None),
    ("beam_regulation_685rpm", "vib_1x_m"),
]
# Runs whose figures are reported, not required (a speed the design did not assume).
REPORTED_ONLY = {"rotor_regulation_force_off_speed"}


def touchdowns_after(log_h5, t0_s):
    with h5py.File(log_h5, "r") as f:
        t = f["truth"]
        time_s = t["time_s"][:]
        touch = t["touchdown_events"][:].astype(np.int64)
    before = touch[time_s < t0_s]
    return int(touch[-1] - (before[-1] if len(before) else 0)) if len(touch) else 0


def window(summary, label):
    for w in summary["windows"]:
        if w["label"] == label:
            return w
    return None


def pct(x):
    return f"{100.0 * x:.3g} %" if x is not None else "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.environ.get("AMB_BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--out", help="keep the run folders here (default: a temporary folder)")
    ap.add_argument("--only", default="*", help="experiments matching this glob")
    ap.add_argument("--json", help="write the figures as JSON")
    a = ap.parse_args()
    sim = os.path.join(a.build, "bin", "amb-sim")
    if not os.path.exists(sim):
        sys.exit(f"amb regulation: {sim} not found (build first: ./amb build)")
    tmp = None
    out = a.out
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="amb_regulation.")
        out = tmp.name
    os.makedirs(out, exist_ok=True)
    results = {}
    ok = True
    for name, quantity in RUNS:
        if not fnmatch.fnmatch(name, a.only):
            continue
        folder = os.path.join(out, name)
        cmd = [sim, os.path.join(EXPERIMENTS, name + ".toml"), "--out", folder]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            print(p.stdout[-3000:], p.stderr[-3000:])
            print(f"FAILED {name}: amb-sim exited {p.returncode}")
            ok = False
            continue
        s = json.load(open(os.path.join(folder, "summary.json")))
        lift = window(s, "lift_off")
        td = touchdowns_after(os.path.join(folder, "log.h5"), lift["t1_s"] if lift else 0.0)
        r = {"stable": s["stable"], "touchdowns_after_lift_off": td, "regulation": s["regulation"],
             "on": window(s, "regulator_on"), "off": window(s, "regulator_off"), "quantity": quantity,
             "folder": folder}
        run_ok = s["stable"] and td == 0
        if quantity is not None and name not in REPORTED_ONLY:
            for ch, c in s["regulation"]["channels"].items():
                q = c[quantity + "_ratio"]
                run_ok = run_ok and q is not None and q <= 0.10
                if quantity == "force_1x_N":
                    run_ok = run_ok and c["ctl_1x_V_ratio"] is not None and c["ctl_1x_V_ratio"] <= 0.40
        r["ok"] = run_ok
        ok = ok and run_ok
        results[name] = r

    if all(k in results for k in ("rotor_regulation_none", "rotor_regulation_displacement", "rotor_regulation_force")):
        print("\nTable 1 (table 5.1 simulated): 6000 rpm, 6 samples of loop delay (0.5 ms), window regulator_on;")
        print("change against no regulation; the dissertation's measured figures and their change beside.\n")
        print("| row | channel | vib pk-pk (um) | change | ctl pk-pk (V) | change | vib 1X (um) | ctl 1X (V) |"
              " dissertation vib pk-pk (um) | change | dissertation ctl pk-pk (V) | change |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        base = results["rotor_regulation_none"]["on"]["channels"]
        for row, key in (("without regulation", "none"), ("vibration regulator", "displacement"),
                         ("force regulator", "force")):
            w = results["rotor_regulation_" + key]["on"]["channels"]
            for i, ch in enumerate(CHANNELS):
                c, b = w[ch], base[ch]
                d, db = DISSERTATION[key], DISSERTATION["none"]
                print(f"| {row} | {ch} | {1e6 * c['vib_pkpk_m']:.4g} | {pct(c['vib_pkpk_m'] / b['vib_pkpk_m'])} | "
                      f"{c['ctl_pkpk_V']:.4g} | {pct(c['ctl_pkpk_V'] / b['ctl_pkpk_V'])} | {1e6 * c['vib_1x_m']:.4g} | "
                      f"{c['ctl_1x_V']:.4g} | {1e3 * d['vib'][i]:.4g} | {pct(d['vib'][i] / db['vib'][i])} | "
                      f"{d['ctl'][i]:.4g} | {pct(d['ctl'][i] / db['ctl'][i])} |")
    print("\nTable 2: each run's regulator_on against its own regulator_off (1X; done when the regulated "
          "quantity <= 10 %, force: control voltage <= 40 %)\n")
    print("| experiment | regulated | " + " | ".join(f"{ch} regulated / ctl 1X" for ch in CHANNELS) +
          " | stable, touchdowns after lift-off | verdict |")
    print("|---|---|" + "---|" * len(CHANNELS) + "---|---|")
    for name, r in results.items():
        if r["quantity"] is None or r["regulation"] is None:
            continue
        chans = r["regulation"]["channels"]
        cells = []
        for ch in (CHANNELS if "DEX" in chans else list(chans)):
            c = chans[ch]
            cells.append(f"{pct(c[r['quantity'] + '_ratio'])} / {pct(c['ctl_1x_V_ratio'])}")
        while len(cells) < len(CHANNELS):
            cells.append("")
        verdict = "reported" if name in REPORTED_ONLY else ("ok" if r["ok"] else "FAILED")
        print(f"| {name} | {r['quantity']} | " + " | ".join(cells) +
              f" | {r['stable']}, {r['touchdowns_after_lift_off']} | {verdict} |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({k: {kk: vv for kk, vv in v.items() if kk != "folder"} for k, v in results.items()}, f,
                      indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
