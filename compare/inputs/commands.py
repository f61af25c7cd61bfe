"""Command profiles: an actuator's control over time, in its own unit, as scenario files write
them (``left_command``, ``right_command``).

The same types as the voltage profiles (``ddxval.voltage``), with unit-free keys, since the
unit is the actuator's (V for a DC motor, N m before the gear for a torque motor, rad/s for a
velocity servo: ``ddxval.scenario.Scenario.command_unit``):

=========== ===================================================== ============================
``type``    keys                                                  u(t)
=========== ===================================================== ============================
``constant`` ``value``                                            constant
``step``    ``before``, ``after``, ``time_s``                     before until time_s, then after
``ramp``    ``start``, ``end``, ``start_s``, ``end_s``            linear between, held outside
``table``   ``times_s``, ``values``                               piecewise linear
``sine``    ``offset``, ``amplitude``, ``frequency_Hz``,          offset + amplitude sin(2 pi f
            optional ``phase_rad``                                t + phase)
=========== ===================================================== ============================
"""

from __future__ import annotations

UNIT_FREE_KEYS: dict[str, dict[str, str]] = {
    "constant": {"value": "voltage_V"},
    "step": {"before": "before_V", "after": "after_V", "time_s": "time_s"},
    "ramp": {"start": "start_V", "end": "end_V", "start_s": "start_s", "end_s": "end_s"},
    "table": {"times_s": "times_s", "values": "voltages_V"},
    "sine": {"offset": "offset_V", "amplitude": "amplitude_V", "frequency_Hz": "frequency_Hz",
             "phase_rad": "phase_rad"},
}  # fmt: skip
"""Each command type's keys -> the voltage profile's keys of the same meaning."""


def as_voltage_table(table: dict[str, object]) -> dict[str, object]:
    """A command's table in the voltage profile's keys (unknown keys kept, for the voltage
    reader to refuse by their own name: ``command_key``)."""
    keys = UNIT_FREE_KEYS.get(table.get("type"), {})  # type: ignore[arg-type]
    return {keys.get(key, key): value for key, value in table.items()}


def command_key(field: str, kind: object) -> str:
    """A voltage profile's key as the command's table names it (``voltage_V`` -> ``value``),
    for messages about a command."""
    head, dot, key = field.rpartition(".")
    for unit_free, voltage in UNIT_FREE_KEYS.get(kind, {}).items():  # type: ignore[arg-type]
        if key == voltage:
            return f"{head}{dot}{unit_free}"
    return field


def command_table(voltage_table: dict[str, object]) -> dict[str, object]:
    """A profile's table with unit-free keys, from its voltage table (``profile_table``)."""
    keys = UNIT_FREE_KEYS[voltage_table["type"]]  # type: ignore[index]
    back = {voltage: unit_free for unit_free, voltage in keys.items()}
    return {back.get(key, key): value for key, value in voltage_table.items()}
