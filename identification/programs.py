"""The identification's runs off the twin: their programs written for a real drive
(``identify --export-program``), and the twin's runs written as a drive's scope would
have logged them (``identify --save-logs``); ``logs`` reads such logs back."""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Mapping

import numpy as np

from gantry_twin.twin.outputs import moved_into
from gantry_twin.twin.series import write_series

from .bench import Bench, Captured
from .logs import MACHINE_FILE, MIN_RATE_HZ, SETPOINTS, Machine, machine_toml

__all__ = ["PROGRAM_COLUMNS", "export_programs", "save_logs"]

PROGRAM_COLUMNS = ("time_s", *SETPOINTS, "vx1_ref_m_s", "vx2_ref_m_s", "vy_ref_m_s",
                   "ax1_ref_m_s2", "ax2_ref_m_s2", "ay_ref_m_s2")
EXCITATION_COLUMNS = ("F1_excitation_N", "F2_excitation_N", "Fy_excitation_N")
README = "README.txt"


def _program_table(captured: Captured) -> tuple[list[str], np.ndarray]:
    reference = captured.recording.reference
    names = list(PROGRAM_COLUMNS)
    parts = [reference.time[:, None], reference.position, reference.velocity,
             reference.acceleration]
    excitation: Callable[[int], np.ndarray] | None = getattr(captured.controller, "excitation",
                                                             None)
    if excitation is not None:
        names += EXCITATION_COLUMNS
        parts.append(excitation(len(reference.time)))
    return names, np.column_stack(parts)


def _gains(controller: object) -> list[str]:
    lines = []
    for axis, gains in getattr(controller, "loops", ()):
        lines.append(f"    {axis}: kp {gains.kp:.6g}, ki {gains.ki:.6g}, kd {gains.kd:.6g} "
                     "(N/m, N/(m s), N s/m)")
    return lines


def _readme(captured: Mapping[str, Captured], bench: Bench) -> str:
    limits = bench.twin.force_limits
    lines = [
        "gantry-twin identification programs",
        "",
        "Run each file on the machine, in this order, each from rest at its first set-point,",
        f"at the control rate {bench.rate_hz:g} Hz (one row per control tick; time in s,",
        "positions in m, velocities in m/s, accelerations in m/s^2; X1, X2 the two X drives,",
        "Y the cross-arm's), under independent PID loops per motor with the gains below",
        "(tuned from the nameplate values); where a file has F*_excitation_N columns, add",
        "those forces to the PID output. The traverse runs feed the set-point's",
        "acceleration and velocity forward (mass and viscous friction); the others do not.",
        "",
        "Safe ranges (the twin of the nameplate machine stays inside them):",
        f"  stroke: +-{bench.stroke:g} m on X1, X2 and Y; |X1 - X2| within "
        f"{bench.yaw_limit * bench.rail_spacing:.4g} m (yaw {bench.yaw_limit:g} rad)",
        f"  speed: {bench.v_max:g} m/s; acceleration: {bench.a_max:g} m/s^2",
        f"  force: F1, F2 within +-{limits[0]:g} N, Fy within +-{limits[2]:g} N",
        "",
        "Log with the drive's scope, from each program's first row to its last, at",
        f"{MIN_RATE_HZ:g} Hz or faster, one file per run named as the program (<run>.csv",
        "or .parquet). Log at the control rate if the drive can: a slower log keeps the",
        "D term's noise force near its own rate, which folds onto the friction averages",
        "(every third sample: frictions within a few %, not 0.1 %). The columns:",
        "  time_s, x1_m, x2_m, y_m (encoders), F1_N, F2_N, Fy_N (commanded forces),",
        "  x1_ref_m, x2_ref_m, y_ref_m (set-points), optionally vx1_m_s, vx2_m_s, vy_m_s.",
        "A map file (--map MAP.toml) names the drive's own columns and units, e.g.",
        '  x1_m = {column = "Pos_Axis1", scale = 1e-6}   # logged in um',
        f"and {MACHINE_FILE} in the log folder states the ruler's L_b and L_h",
        "(rail_spacing_m, payload_length_m), the ticks averaged per fitted sample",
        "(interval) and the drives' settings ([drive] bandwidth_hz, delay_ticks;",
        "[saturation] peak_force). Then: gantry-twin identify --from-logs LOGS [--map MAP.toml]",
        "",
    ]
    gains = {name: _gains(run.controller) for name, run in captured.items()}
    shared = next(iter(gains.values()), [])
    same = all(g == shared for g in gains.values())
    if same:
        lines += ["The loops' gains, every run:", *shared, ""]
    lines.append("Runs:")
    for name, run in captured.items():
        recording = run.recording
        peak = np.max(np.abs(recording.force), axis=0)
        lines.append(f"  {name}.csv: {recording.reference.time[-1]:.3f} s; peak force on the "
                     f"nameplate twin F1 {peak[0]:.4g} N, F2 {peak[1]:.4g} N, "
                     f"Fy {peak[2]:.4g} N")
        if not same:
            lines += gains[name]
    return "\n".join(lines) + "\n"


def export_programs(captured: Mapping[str, Captured], bench: Bench, folder: str | pathlib.Path
                    ) -> list[pathlib.Path]:
    """Writes each run's program (``PROGRAM_COLUMNS``, excitation forces where it injects
    them) and a README.txt into ``folder``; the paths written."""
    folder = pathlib.Path(folder)
    with moved_into(folder) as staging:
        for name, run in captured.items():
            names, table = _program_table(run)
            np.savetxt(staging / f"{name}.csv", table, delimiter=",", fmt="%.17g",
                       header=",".join(names), comments="")
        (staging / README).write_text(_readme(captured, bench), encoding="utf-8")
    return [folder / f"{name}.csv" for name in captured] + [folder / README]


def save_logs(captured: Mapping[str, Captured], machine: Machine, folder: str | pathlib.Path
              ) -> list[pathlib.Path]:
    """Writes each run as a drive's scope would have logged it (``run --series``'s columns)
    and ``machine.toml`` into ``folder``; the paths written."""
    folder = pathlib.Path(folder)
    with moved_into(folder) as staging:
        for name, run in captured.items():
            write_series(staging / f"{name}.csv", run.recording)
        (staging / MACHINE_FILE).write_text(machine_toml(machine), encoding="utf-8")
    return [folder / f"{name}.csv" for name in captured] + [folder / MACHINE_FILE]

