"""The options of the MAVLink bridge and of the fake vehicle, without pymavlink or numba:
the command line takes its defaults and choices from these dataclasses."""

from __future__ import annotations

from dataclasses import dataclass

from ..values import not_positive

__all__ = ["MODES", "ON_EXIT", "POSITIONS", "FakeOptions", "FlightOptions"]

POSITIONS = {"local": "LOCAL_POSITION_NED", "global": "GLOBAL_POSITION_INT"}
MODES = ("OFFBOARD", "GUIDED")  # PX4's offboard mode, ArduPilot's
# what the bridge asks of a vehicle it loses or when the flight ends: nothing (the
# autopilot's own failsafe: PX4 leaves OFFBOARD after COM_OF_LOSS_T), hold position
# (loiter) or land, where it is
ON_EXIT = ("none", "hold", "land")


RATES = (0.1, 1000.0)  # Hz, of setpoints or of a fake vehicle's physics and reports
MOST_SPEEDUP = 1000.0  # a vehicle clock at most this many times the wall clock's


def clock_problems(rate: float, speedup: float) -> list[str]:
    """--rate within RATES and --speedup at most MOST_SPEEDUP: a period of 1e-300 s of
    vehicle time never advanced a fake vehicle, one of 1e300 s overflowed the sleep."""
    p = []
    if not RATES[0] <= rate <= RATES[1]:
        p.append(f"--rate = {rate:g} Hz must lie in [{RATES[0]:g}, {RATES[1]:g}]")
    if speedup > MOST_SPEEDUP:
        p.append(f"--speedup = {speedup:g} must be at most {MOST_SPEEDUP:g}")
    return p


@dataclass(frozen=True)
class FlightOptions:
    """How the bridge flies: setpoints at rate Hz and vehicles lost after timeout s
    (both in vehicle time), vehicle clocks speedup times the wall clock's (a fake vehicle
    or a SITL run faster than real time), positions from LOCAL_POSITION_NED ("local",
    its NED origin at the scenario's origin) or GLOBAL_POSITION_INT ("global", through
    world.geo_origin), arming and a mode change only when asked, up to wait s (wall) for
    every vehicle's first position, an end once the formation has held for hold_time
    when until_formed, and on_exit (ON_EXIT) asked of a vehicle when it is lost and of
    every vehicle when the flight ends."""

    rate: float = 10.0
    timeout: float = 1.0
    speedup: float = 1.0
    position: str = "local"
    arm: bool = False
    mode: str | None = None
    wait: float = 30.0
    until_formed: bool = False
    on_exit: str = "none"

    def problems(self) -> list[str]:
        """What is wrong with these options, each naming the option and its bound."""
        p = not_positive((("rate", self.rate), ("timeout", self.timeout),
                          ("speedup", self.speedup), ("wait", self.wait)))  # fmt: skip
        p += clock_problems(self.rate, self.speedup) if not p else []
        if not p and self.timeout < 1.0 / self.rate:
            p.append(f"--timeout = {self.timeout:g} s must be at least one setpoint period "
                     f"(1 / --rate = {1.0 / self.rate:g} s)")  # fmt: skip
        if self.position not in POSITIONS:
            p.append(f"--position = {self.position!r} must be one of {', '.join(POSITIONS)}")
        if self.on_exit not in ON_EXIT:
            p.append(f"--on-exit = {self.on_exit!r} must be one of {', '.join(ON_EXIT)}")
        if self.mode is not None and self.mode not in MODES:
            p.append(f"--mode = {self.mode!r} must be OFFBOARD (PX4) or GUIDED (ArduPilot)")
        return p


@dataclass(frozen=True)
class FakeOptions:
    """How a fake vehicle flies and reports.

    Attributes
    ----------
    rate : float
        Physics steps and position messages per second (Hz, vehicle time).
    speedup : float
        The vehicle's clock runs this many times faster than the wall clock.
    system_id : int
        Its MAVLink system id.
    setpoint_timeout : float
        How long (s) a setpoint is obeyed; after that a constant-speed vehicle flies on
        with its last command, a forward-only one circles at its tightest turn.
    global_position : bool
        Send ``GLOBAL_POSITION_INT`` as well (through ``world.geo_origin``; the ``geo``
        extra).
    """

    rate: float = 25.0
    speedup: float = 1.0
    system_id: int = 1
    setpoint_timeout: float = 0.5
    global_position: bool = False

    def problems(self) -> list[str]:
        """What is wrong with these options, each naming the option and its bound."""
        p = not_positive((("rate", self.rate), ("speedup", self.speedup),
                          ("setpoint-timeout", self.setpoint_timeout)))  # fmt: skip
        return p or clock_problems(self.rate, self.speedup)
