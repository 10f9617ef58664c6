#!/usr/bin/python3
"""How good was the shore's forecast in a realtime run ([realtime] forecast_steps)?

    /usr/bin/python3 tools/forecast_error.py RUN/log.h5

For every step the rig played from a forecast (/truth applied_forecast_index > 0), the voltages it applied
are compared with the command the shore computed for that step itself (/command_shore, from_step = the
step minus the design loop delay), when that command was logged: it came late, or not at all. Beside it,
the error two others would have made: a zero-order hold (the command the forecast came with, held) and
the periodic forecast (that command plus the change the commands made over the same samples one
revolution earlier, core/control/periodic_forecast.hpp, here to the nearest sample; only where the
rotor turned faster than 2 pi / (32 Ts) ... 2 pi / (4096 Ts) allows). Per range of forecast entries, as the
largest channel error per step (median and maximum, mV).

Exit status 2 when the log cannot be read or holds no forecast steps.
"""
import sys

import h5py
import numpy as np

RANGES = [(1, 4), (5, 8), (9, 16), (17, 32)]


def main(path):
    try:
        f = h5py.File(path, "r")
        truth, shore = f["truth"], f["command_shore"]
        loop = int(f.attrs["loop_steps"])
        rate_hz = float(f.attrs["sample_rate_hz"])
        index = truth["applied_forecast_index"][:]
    except (OSError, KeyError) as e:
        print(f"forecast_error: {path}: {e}", file=sys.stderr)
        return 2
    played = np.nonzero(index > 0)[0]
    if len(played) == 0:
        print(f"forecast_error: {path}: no step played a forecast", file=sys.stderr)
        return 2
    steps = truth["step"][played].astype(np.int64)
    base = truth["applied_from_step"][played].astype(np.int64)
    applied = truth["applied_command_V"][played]
    speed = truth["speed_rad_s"][played]
    channels = int(truth["channel_count"][0])
    row = {int(s): i for i, s in enumerate(shore["from_step"][:])}
    commands = shore["command_V"][:]
    entries, forecast_err, hold_err, periodic_err = [], [], [], []
    for j in range(len(played)):
        own, held = row.get(int(steps[j]) - loop), row.get(int(base[j]))
        if own is None or held is None:
            continue
        entries.append(index[played[j]])
        forecast_err.append(np.abs(applied[j, :channels] - commands[own, :channels]).max())
        hold_err.append(np.abs(commands[held, :channels] - commands[own, :channels]).max())
        err = np.nan
        if speed[j] > 0:
            n = int(round(2 * np.pi / speed[j] * rate_hz))  # samples of a revolution
            a, b = row.get(int(steps[j]) - loop - n), row.get(int(base[j]) - n)
            if 32 <= n <= 4096 and a is not None and b is not None:
                periodic = commands[held] + commands[a] - commands[b]
                err = np.abs(periodic[:channels] - commands[own, :channels]).max()
        periodic_err.append(err)
    entries, forecast_err, hold_err, periodic_err = map(np.array, (entries, forecast_err, hold_err, periodic_err))
    print(f"{path}: {len(played)} steps played a forecast, {len(entries)} with the shore's own command logged")
    print("| entries | steps | forecast error median / max (mV) | hold error | periodic error (steps) |")
    print("| --- | --- | --- | --- | --- |")
    for lo, hi in RANGES:
        sel = (entries >= lo) & (entries <= hi)
        if sel.any():
            fe, he = 1e3 * forecast_err[sel], 1e3 * hold_err[sel]
            pe = 1e3 * periodic_err[sel]
            pe = pe[np.isfinite(pe)]
            pcell = f"{np.median(pe):.2f} / {pe.max():.1f} ({len(pe)})" if len(pe) else "-"
            print(f"| {lo}-{hi} | {sel.sum()} | {np.median(fe):.2f} / {fe.max():.1f} | {np.median(he):.2f} / {he.max():.1f} "
                  f"| {pcell} |")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
