#!/usr/bin/python3
"""How good was the shore's forecast in a realtime run ([realtime] forecast_steps)?

    /usr/bin/python3 tools/forecast_error.py RUN/log.h5

For every step the rig played from a forecast (/truth applied_forecast_index > 0), the voltages it applied
are compared with the command the shore computed for that step itself (/command_shore, from_step = the
step minus the design loop delay), when that command was logged: it came late, or not at all. Beside it,
the error a zero-order hold would have made: the command the forecast came with, held. Both per range of
forecast entries, as the largest channel error per step (median and maximum, mV).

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
    channels = int(truth["channel_count"][0])
    row = {int(s): i for i, s in enumerate(shore["from_step"][:])}
    commands = shore["command_V"][:]
    entries, forecast_err, hold_err = [], [], []
    for j in range(len(played)):
        own, held = row.get(int(steps[j]) - loop), row.get(int(base[j]))
        if own is None or held is None:
            continue
        entries.append(index[played[j]])
        forecast_err.append(np.abs(applied[j, :channels] - commands[own, :channels]).max())
        hold_err.append(np.abs(commands[held, :channels] - commands[own, :channels]).max())
    entries, forecast_err, hold_err = map(np.array, (entries, forecast_err, hold_err))
    print(f"{path}: {len(played)} steps played a forecast, {len(entries)} with the shore's own command logged")
    print("| entries | steps | forecast error median / max (mV) | hold error median / max (mV) |")
    print("| --- | --- | --- | --- |")
    for lo, hi in RANGES:
        sel = (entries >= lo) & (entries <= hi)
        if sel.any():
            fe, he = 1e3 * forecast_err[sel], 1e3 * hold_err[sel]
            print(f"| {lo}-{hi} | {sel.sum()} | {np.median(fe):.2f} / {fe.max():.1f} | {np.median(he):.2f} / {he.max():.1f} |")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
