#!/usr/bin/env python3
"""Unbalance compensation at time-varying speed (issue 17, dissertation 4.3, 6.1-6.2): every differential-
regulator experiment of configs/experiments/ through amb-sim (lockstep), and the tables the README quotes.

  ./amb dre [--out DIR] [--only GLOB] [--json FILE]

Table 1: the rotor sweep 1000 -> 7500 rpm at 1000 rpm/s, per window of 1000 rpm, the 1X control voltage
and the AMB force's 1X with the differential regulator (rotor_dre_sweep: the voltage regulated, the
anti-stable zero dynamics on their bounded solution), the dissertation's K_r-stabilized DRE regulating the
force (rotor_dre_sweep_stabilized), the frozen-speed regulator (rotor_frozen_sweep) and the table of
constant-speed regulators every 500 rpm (rotor_lut_sweep) over without a regulator (rotor_sweep_none), the
worst channel each (done when: above 2000 rpm, the DRE's at most 30 %). Table 2: the largest transient deviation during the sweep (t >= 1 s) of each: the largest |control
voltage| and |AMB force| from log.h5, and the largest 1X force ratio of any sweep window. Table 3: the
rotor at 7500 rpm, the regulator switched on at 2 s (its regulator_on over regulator_off). Table 4: the
beam, the 1X tilt with the regulator over without (done when: at most 20 %, and no rail touched after the
lift-off) and its largest tilt against the rail angle; and the unbalance's size (done when: without the
regulator the largest tilt while 1200 rpm is held, beam_ramp_1200_none's hold_1200rpm, is 70-90 % of the
rail angle, figure 6.12, with no rail touched after the lift-off). 1X is fitted at the keyphasor angle of
each sample (core/monitor/metrics.hpp), so it holds at varying speed. Table 5: state feedback against output feedback
(the dissertation's figures 6.3-6.4 beside 6.5-6.6): the 1X control voltage with the differential regulator
over without, per window, worst channel, with the controller on the plant's truth (rotor_dre_sweep_state over
rotor_sweep_none_state; rotor_dre_7500rpm_state's regulator_on over its regulator_off) and on its observer's
estimate (rotor_dre_sweep over rotor_sweep_none; rotor_dre_7500rpm).

Exit status 0 when every done-when figure is met, 1 otherwise, 2 for bad arguments.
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

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from amb_regulation import touchdowns_after, window, pct  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXPERIMENTS = os.path.join(ROOT, "configs", "experiments")
RAIL_RAD = 0.013
RAIL_BAND = (0.70, 0.90)  # the unregulated beam's largest tilt at 1200 rpm, of the rail angle (figure 6.12)

ROTOR_SWEEP = ["rotor_sweep_none", "rotor_dre_sweep", "rotor_dre_sweep_stabilized", "rotor_frozen_sweep",
               "rotor_lut_sweep"]
ROTOR_REGULATED = ROTOR_SWEEP[1:]
ROTOR_STATE = ["rotor_sweep_none_state", "rotor_dre_sweep_state", "rotor_dre_7500rpm_state"]
RUNS = ROTOR_SWEEP + ROTOR_STATE + ["rotor_dre_7500rpm", "beam_ramp_1200_none", "beam_dre_ramp_1200", "beam_updown_685_none",
                      "beam_dre_updown_685", "beam_dre_980rpm", "beam_dre_685rpm"]
BEAM_PAIRS = [("beam_dre_ramp_1200", "beam_ramp_1200_none"), ("beam_dre_updown_685", "beam_updown_685_none")]


def ratios(run, base, label, q):
    a, b = window(run, label), window(base, label)
    return [a["channels"][ch][q] / b["channels"][ch][q] for ch in a["channels"] if b["channels"][ch][q] > 0]


def rail_band_ok(peak_of_rail, touchdowns):
    """The unbalance's done-when: the largest tilt without the regulator within RAIL_BAND of the rail
    angle and no rail touched after the lift-off."""
    return RAIL_BAND[0] <= peak_of_rail <= RAIL_BAND[1] and touchdowns == 0


def largest_after(folder, t0_s):
    """Largest |command| (V) and |AMB force| (N) from t0_s on, any channel, from log.h5's truth."""
    with h5py.File(os.path.join(folder, "log.h5"), "r") as f:
        t = f["truth"]
        keep = t["time_s"][:] >= t0_s
        n = int(t["channel_count"][0])
        u = np.asarray(t["applied_command_V"][:])[keep][:, :n]
        force = np.asarray(t["force_N"][:])[keep][:, :n]
        return {"command": float(np.max(np.abs(u))), "force": float(np.max(np.abs(force)))}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.environ.get("AMB_BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--out", help="keep the run folders here (default: a temporary folder)")
    ap.add_argument("--only", default="*", help="experiments matching this glob")
    ap.add_argument("--json", help="write the figures as JSON")
    a = ap.parse_args()
    sim = os.path.join(a.build, "bin", "amb-sim")
    if not os.path.exists(sim):
        sys.exit(f"amb dre: {sim} not found (build first: ./amb build)")
    tmp = None
    out = a.out
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="amb_dre.")
        out = tmp.name
    os.makedirs(out, exist_ok=True)
    s, folders = {}, {}
    ok = True
    for name in RUNS:
        if not fnmatch.fnmatch(name, a.only):
            continue
        folder = os.path.join(out, name)
        p = subprocess.run([sim, os.path.join(EXPERIMENTS, name + ".toml"), "--out", folder, "--no-plots"],
                           capture_output=True, text=True)
        if p.returncode != 0:
            print(p.stdout[-3000:], p.stderr[-3000:])
            print(f"FAILED {name}: amb-sim exited {p.returncode}")
            ok = False
            continue
        s[name] = json.load(open(os.path.join(folder, "summary.json")))
        folders[name] = folder
    figures = {}

    if all(k in s for k in ROTOR_SWEEP):
        base = s["rotor_sweep_none"]
        labels = [w["label"] for w in base["windows"] if w["label"].startswith(("sweep_", "hold_"))]
        print("\nTable 1: rotor sweep 1000 -> 7500 rpm at 1000 rpm/s; 1X control voltage / AMB force 1X over "
              "without a regulator, worst channel\n")
        print("| window | DRE ctl 1X | DRE force 1X | DRE with K_r (force) ctl 1X | force 1X | frozen ctl 1X | "
              "frozen force 1X | table ctl 1X | table force 1X | DRE done when (<= 30 % above 2000 rpm) |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for lab in labels:
            row = [lab]
            for run in ROTOR_REGULATED:
                row += [pct(max(ratios(s[run], base, lab, "ctl_1x_V"))),
                        pct(max(ratios(s[run], base, lab, "force_1x_N")))]
            above = not lab.startswith("sweep_1000")
            v = max(ratios(s["rotor_dre_sweep"], base, lab, "ctl_1x_V"))
            verdict = ("ok" if v <= 0.30 else "NOT MET") if above else "-"
            ok = ok and (v <= 0.30 or not above)
            figures.setdefault("rotor_sweep", {})[lab] = {
                run: {"ctl_1x": max(ratios(s[run], base, lab, "ctl_1x_V")),
                      "force_1x": max(ratios(s[run], base, lab, "force_1x_N"))}
                for run in ROTOR_REGULATED}
            print("| " + " | ".join(row) + f" | {verdict} |")
        print("\nTable 2: the largest transient deviation during the sweep (t >= 1 s)\n")
        print("| run | largest |command| (V) | largest |AMB force| (N) | largest 0-pk vibration (um) |"
              " largest force 1X of a window (N) | stable, touchdowns after lift-off |")
        print("|---|---|---|---|---|---|")
        for run in ROTOR_SWEEP:
            ws = [w for w in s[run]["windows"] if w["label"].startswith(("sweep_", "hold_"))]
            big = largest_after(folders[run], 1.0)
            vib = max(c["vib_0pk_m"] for w in ws for c in w["channels"].values())
            ctl = max(c["ctl_pkpk_V"] for w in ws for c in w["channels"].values())
            f1x = max(c["force_1x_N"] for w in ws for c in w["channels"].values())
            td = touchdowns_after(os.path.join(folders[run], "log.h5"), window(s[run], "lift_off")["t1_s"])
            figures.setdefault("rotor_transient", {})[run] = {"command_V": big["command"], "force_N": big["force"],
                                                              "vib_0pk_m": vib, "ctl_pkpk_V": ctl, "force_1x_N": f1x}
            print(f"| {run} | {big['command']:.4g} | {big['force']:.4g} | {1e6 * vib:.4g} | {f1x:.4g} | "
                  f"{s[run]['stable']}, {td} |")
    if "rotor_dre_7500rpm" in s and s["rotor_dre_7500rpm"]["regulation"]:
        print("\nTable 3: rotor at 7500 rpm, the DRE switched on at 2 s: regulator_on over regulator_off\n")
        print("| channel | vib 1X | ctl 1X | force 1X |")
        print("|---|---|---|---|")
        for ch, c in s["rotor_dre_7500rpm"]["regulation"]["channels"].items():
            print(f"| {ch} | {pct(c['vib_1x_m_ratio'])} | {pct(c['ctl_1x_V_ratio'])} | {pct(c['force_1x_N_ratio'])} |")
    print("\nTable 4: the beam (1.58 ms of loop delay), 1X tilt with the DRE over without; largest tilt / rail\n")
    print("| run | window | 1X tilt with / without | largest tilt with / without (of 13 mrad) | verdict |")
    print("|---|---|---|---|---|")
    for run, base in BEAM_PAIRS:
        if run not in s or base not in s:
            continue
        td = touchdowns_after(os.path.join(folders[run], "log.h5"), window(s[run], "lift_off")["t1_s"])
        for w in s[run]["windows"]:
            if not w["judged"]:
                continue
            r = ratios(s[run], s[base], w["label"], "vib_1x_m")[0]
            wb = window(s[base], w["label"])
            z, zb = w["channels"]["THETA"]["vib_0pk_m"], wb["channels"]["THETA"]["vib_0pk_m"]
            good = r <= 0.20 and td == 0
            ok = ok and good
            figures.setdefault("beam", {}).setdefault(run, {})[w["label"]] = {"tilt_1x": r, "tilt_0pk": z,
                                                                             "tilt_0pk_none": zb}
            print(f"| {run} | {w['label']} | {pct(r)} | {pct(z / RAIL_RAD)} / {pct(zb / RAIL_RAD)} | "
                  f"{'ok' if good else 'NOT MET'} (touchdowns after lift-off {td}) |")
    for run in ("beam_dre_980rpm", "beam_dre_685rpm"):
        if run in s and s[run]["regulation"]:
            c = s[run]["regulation"]["channels"]["THETA"]
            td = touchdowns_after(os.path.join(folders[run], "log.h5"), window(s[run], "lift_off")["t1_s"])
            good = c["vib_1x_m_ratio"] <= 0.20 and td == 0
            ok = ok and good
            print(f"| {run} | regulator_on / regulator_off | {pct(c['vib_1x_m_ratio'])} | "
                  f"{pct(window(s[run], 'regulator_on')['channels']['THETA']['vib_0pk_m'] / RAIL_RAD)} / "
                  f"{pct(window(s[run], 'regulator_off')['channels']['THETA']['vib_0pk_m'] / RAIL_RAD)} | "
                  f"{'ok' if good else 'NOT MET'} (touchdowns after lift-off {td}) |")
    if "beam_ramp_1200_none" in s:
        run = "beam_ramp_1200_none"
        td = touchdowns_after(os.path.join(folders[run], "log.h5"), window(s[run], "lift_off")["t1_s"])
        peak = window(s[run], "hold_1200rpm")["channels"]["THETA"]["vib_0pk_m"] / RAIL_RAD
        good = rail_band_ok(peak, td)
        ok = ok and good
        figures.setdefault("beam", {}).setdefault(run, {})["hold_1200rpm"] = {"tilt_0pk_of_rail": peak}
        print(f"| {run} | hold_1200rpm, no regulator | - | {pct(peak)} (done when "
              f"{pct(RAIL_BAND[0])}-{pct(RAIL_BAND[1])}) | {'ok' if good else 'NOT MET'} "
              f"(touchdowns after lift-off {td}) |")
    pairs = {"state": ("rotor_dre_sweep_state", "rotor_sweep_none_state"), "output": ("rotor_dre_sweep", "rotor_sweep_none")}
    if all(r in s for p in pairs.values() for r in p):
        print("\nTable 5: state feedback (the plant's truth, figure 6.3) vs output feedback (the observer, figure 6.5): "
              "1X control voltage with the DRE over without, worst channel\n")
        print("| window | state feedback: with / without | output feedback: with / without | "
              "state: without (V, worst channel) | output: without (V) |")
        print("|---|---|---|---|---|")
        for w in s["rotor_sweep_none_state"]["windows"]:
            lab = w["label"]
            if not w["judged"]:
                continue
            row = {k: max(ratios(s[run], s[base], lab, "ctl_1x_V")) for k, (run, base) in pairs.items()}
            without = {k: max(c["ctl_1x_V"] for c in window(s[base], lab)["channels"].values())
                       for k, (run, base) in pairs.items()}
            figures.setdefault("state_vs_output", {})[lab] = {"state": row["state"], "output": row["output"]}
            print(f"| {lab} | {pct(row['state'])} | {pct(row['output'])} | {without['state']:.4g} | "
                  f"{without['output']:.4g} |")
    for run in ("rotor_dre_7500rpm_state", "rotor_dre_7500rpm"):
        if run in s and s[run]["regulation"]:
            worst = max(c["ctl_1x_V_ratio"] for c in s[run]["regulation"]["channels"].values())
            figures.setdefault("state_vs_output_7500rpm", {})[run] = worst
            print(f"| 7500 rpm, {run}: regulator_on / regulator_off | "
                  f"{pct(worst) if run.endswith('_state') else '-'} | {pct(worst) if not run.endswith('_state') else '-'} | | |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(figures, f, indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
