"""The hard cases of issue 11, as fixed cases on small sets (few speeds, two revolutions) that build
in seconds: each is what a rig made that gearcore's own fitted model did not, and each has one right
answer, which ``support.hidden_effects.judge`` checks.

    from support.hard_cases import HARD_CASES, hard_case
    case = hard_case("ripple_47_3_hz"); path = make_set(case, tmp / "set"); judge(case, diagnose(path))
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

from gearcore.synth import Cause, SensorChain

from .hidden_effects import Case

SPEEDS_RPM = (500.0, 1100.0, 1700.0, 2300.0)
TORQUE_NM = (5000.0,)
SENSOR = SensorChain(fs_hz=25600.0, noise_rad=2e-7)


def _case(label: str, causes: tuple[Cause, ...] = (), seed: int = 11, **sensor) -> Case:
    return Case(label=label, seed=seed, causes=causes, sensor=replace(SENSOR, **sensor), speeds_rpm=SPEEDS_RPM,
                torques_Nm=TORQUE_NM, revolutions=2)


def fault_one_mesh_period() -> Case:
    """A tooth fault (depth 0.12) whose stiffness dip lasts one mesh period, not the contact ratio."""
    return _case("fault_one_mesh_period", (Cause("tooth_fault", {"tooth": 23, "depth": 0.12, "width": 1.0}),))


def ripple_47_3_hz() -> Case:
    """Torque ripple of 4 % at 47.3 Hz: off any grid of shaft orders or round frequencies."""
    return _case("ripple_47_3_hz", (Cause("torque_ripple", {"frequency_hz": 47.3, "amplitude": 0.04, "phase": 0.7}),))


def ripple_800_hz() -> Case:
    """Torque ripple of 5 % at 800 Hz: above the range an earlier search covered (2-600 Hz)."""
    return _case("ripple_800_hz", (Cause("torque_ripple", {"frequency_hz": 800.0, "amplitude": 0.05, "phase": -1.1}),))


def null_speed_off() -> Case:
    """No effect; the rig's true speed is 0.05 % above the manifest's rpm."""
    return _case("null_speed_off", speed_error=5e-4)


def null_coloured_noise() -> Case:
    """No effect; coloured (first-order low-pass, 20 Hz) noise of 2e-7 rad on top of the white."""
    return _case("null_coloured_noise", coloured_noise_rad=2e-7, coloured_noise_kind="lowpass")


def half_backlash_plus_5() -> Case:
    """The half backlash 5 % larger (k0 kept: not the catalogue's `backlash`, which keeps k0 B^(1-n)).
    At 30 N m from 2200 rpm on the truth loses contact on the drive flank but never reaches the back
    flank (the preset does not, down to 2 N m up to 4000 rpm): the gap itself cannot be seen, which the
    diagnosis must say, and the drive-flank force k0 B (delta/B)^n changes by 1.05^(1-n) = 0.9759, the
    catalogue's mesh stiffness at that scale."""
    c = _case("half_backlash_plus_5", (Cause("half_backlash", {"scale": 1.05}),))
    return replace(c, speeds_rpm=(1100.0, 2300.0, 2600.0), torques_Nm=(30.0, 5000.0))


def fault_and_stiffness() -> Case:
    """Two causes at once: a tooth fault and a mean mesh stiffness 7 % low."""
    return _case("fault_and_stiffness", (Cause("tooth_fault", {"tooth": 40, "depth": 0.15}),
                                         Cause("mesh_stiffness", {"scale": 0.93})))


def late_start() -> Case:
    """No effect; every record's first sample is 12.3 ms after the once-per-rev marker (t column correct)."""
    return _case("late_start", start_time_s=0.0123)


def late_start_fault() -> Case:
    """A tooth fault in records that start 12.3 ms after the marker: the tooth index tells whether the
    start time was honoured."""
    return _case("late_start_fault", (Cause("tooth_fault", {"tooth": 17, "depth": 0.1}),), start_time_s=0.0123)


HARD_CASES: dict[str, Callable[[], Case]] = {f.__name__: f for f in (
    fault_one_mesh_period, ripple_47_3_hz, ripple_800_hz, null_speed_off, null_coloured_noise, half_backlash_plus_5,
    fault_and_stiffness, late_start, late_start_fault)}


def hard_case(name: str) -> Case:
    """One hard case by name (see ``HARD_CASES``)."""
    if name not in HARD_CASES:
        raise ValueError(f"hard case {name!r}: expected one of {', '.join(HARD_CASES)}")
    return HARD_CASES[name]()
