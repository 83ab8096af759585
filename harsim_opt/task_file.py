"""``[task]`` and ``[workplace]`` tables of scenario files, to posture-prediction objects.

The keys are the field names of :class:`harsim_opt.posture.Task` (``stance``, ``feet``,
``targets``, ``rests``, ``hold``, ``strategy``, ``seat``, ``neutral``, ``preferred_hand``,
``look_at``) and of the :mod:`harsim_opt.environment` items (``kind`` names the
item: floor, table, shelf, seat, crate; then its dimensions, e.g. a table's ``height``,
``depth``, ``width``, ``position``). Angles are in rad; any key ending in ``_deg`` is
given in degrees instead (``backrest_angle_deg = 10``). ``false`` switches off an
optional part (``backrest_height = false``: a stool). Example::

    [workplace.table]
    kind = "table"
    height = 0.9
    position = [0.2, 0.0]          # front edge x, centre y, m
    [task]
    stance = "standing"
    strategy = "squat"
    hold = { item = "crate", hands = ["l", "r"] }
    [[task.targets]]
    landmark = "grip_l"
    position = [0.4, 0.12, 0.93]   # m, or a workplace point "crate.handle_l"
    [[task.rests]]
    part = "forearm_l"
    surface = "table.top"
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import InputError

#: Fields that are angles (rad), so that ``<name>_deg`` may give them in degrees.
ANGLES = ("backrest_angle", "yaw")


def _radians(table: dict, where: str) -> dict:
    """Keys ending in ``_deg`` converted to rad under the name without the suffix."""
    out = {}
    for k, v in table.items():
        if isinstance(k, str) and k.endswith("_deg"):
            if k[:-4] not in ANGLES:
                raise InputError(f"{where}.{k}", v, f"only an angle may be given in degrees: "
                                 f"{', '.join(a + '_deg' for a in ANGLES)}")
            if k[:-4] in table:
                raise InputError(f"{where}.{k}", v,
                                 f"give {k[:-4]} (rad) or {k} (deg), not both")
            values = v if isinstance(v, list) else [v]
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                       for x in values):
                raise InputError(f"{where}.{k}", v, "must be a number of degrees (or a list "
                                 "of them)")
            out[k[:-4]] = ([float(np.radians(x)) for x in v] if isinstance(v, list)
                           else float(np.radians(v)))
        else:
            out[k] = v
    return out


#: Units of the numeric fields of the task and workplace classes that are not lengths in
#: m (for messages); ``""``: a plain number.
UNITS = {"mass": "kg", "backrest_angle": "rad", "yaw": "rad", "stiffness": "N/m",
         "max_force": "N", "friction": "", "weight": "", "orientation": ""}
#: Fields of the task classes that are lengths in m (every numeric field of a workplace
#: item is, but those in :data:`UNITS`).
TASK_LENGTHS = ("position", "midpoint", "width", "look_at")


def _wants_numbers(cls, name: str, kind: str) -> str:
    """What a numeric field allows, in plain words: ``must be a number in m``."""
    from .environment.items import Item

    unit = UNITS.get(name, "m" if issubclass(cls, Item) or name in TASK_LENGTHS else "")
    what = "numbers" if any(t in kind for t in ("ndarray", "tuple", "Mapping")) else "a number"
    if name == "handles":
        what = "{l = [x, y, z], r = [x, y, z]} of numbers"
    return f"must be {what}" + (f" in {unit}" if unit else "") + ", not text"


def _build(cls, table, where: str):
    """``cls(**table)`` with unknown keys and bad values reported by field name."""
    if not isinstance(table, dict):
        raise InputError(where, table, "must be a table")
    table = _radians(table, where)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for k in table:
        if k not in fields:
            raise InputError(f"{where}.{k}", table[k],
                             f"unknown key; allowed: {', '.join(sorted(fields))}")
    table = {k: None if v is False and "None" in str(fields[k].type) else v
             for k, v in table.items()}
    for k, v in table.items():  # a flag must be true or false, not 1 or "yes"
        if str(fields[k].type) == "bool" and not isinstance(v, bool):
            raise InputError(f"{where}.{k}", v, "must be true or false")
        if isinstance(v, bool) and str(fields[k].type) != "bool":
            raise InputError(f"{where}.{k}", v, "must be a value, not true or false"
                             + (" (false switches it off)" if "None" in str(fields[k].type)
                                else ""))
    for k, v in table.items():  # text where the field wants numbers: name the field
        if isinstance(v, str) and "str" not in str(fields[k].type):
            raise InputError(f"{where}.{k}", v, _wants_numbers(cls, k, str(fields[k].type)))
    try:
        return cls(**table)
    except InputError as exc:
        name = exc.field.rsplit(".", 1)[-1].split(" ")[-1]
        raise InputError(f"{where}.{name}", exc.value, exc.allowed) from None
    except (TypeError, ValueError) as exc:
        raise InputError(where, table, f"has a value of the wrong type ({exc})") from None


def workplace_from_dict(data: dict | None):
    """A :class:`~harsim_opt.environment.Workplace` from ``{name: {kind = ..., ...}}``."""
    from .environment import Crate, Floor, Seat, Shelf, Table, Workplace

    kinds = {c.kind: c for c in (Floor, Table, Shelf, Seat, Crate)}
    items = {}
    for name, table in (data or {}).items():
        where = f"workplace.{name}"
        if not isinstance(table, dict):
            raise InputError(where, table, "must be a table with a kind")
        kind = table.get("kind", name)
        if kind not in kinds:
            raise InputError(f"{where}.kind", kind, f"must be one of {', '.join(kinds)}")
        items[name] = _build(kinds[kind], {k: v for k, v in table.items() if k != "kind"},
                             where)
    return Workplace(items)


def check_references(task, workplace) -> None:
    """The task's landmarks, body parts and workplace references exist, no landmark has
    two targets and no body part rests twice on the same surface (it may rest on two
    surfaces): checked when the file is read (with its field), not first when a posture
    is predicted."""
    from .posture.bodyparts import expand_part, part_names

    parts = part_names()
    for i, t in enumerate(task.targets):
        if t.landmark not in parts:
            raise InputError(f"task.targets[{i}].landmark", t.landmark,
                             f"must be a landmark: {', '.join(sorted(parts))}")
        if isinstance(t.position, str):
            _reference(workplace.point, t.position, f"task.targets[{i}].position")
    for i, r in enumerate(task.rests):
        if r.part not in parts:
            raise InputError(f"task.rests[{i}].part", r.part,
                             f"must be a body part: {', '.join(sorted(parts))}")
        _reference(workplace.surface, r.surface, f"task.rests[{i}].surface")
    if task.hold is not None:
        _reference(workplace.__getitem__, task.hold.item, "task.hold.item")
    if task.seat is not None:
        _reference(workplace.__getitem__, task.seat, "task.seat")
    if isinstance(task.look_at, str) and task.look_at != "hands":
        _reference(workplace.point, task.look_at, "task.look_at")
    _once([(t.landmark, [t.landmark]) for t in task.targets], "task.targets[{}].landmark",
          "a landmark has one target")
    _once([(r.part, [(p, r.surface) for p in expand_part(r.part)]) for r in task.rests],
          "task.rests[{}].part", "a body part rests on a surface once (it may rest on "
          "another; a group such as feet is its parts)")


def _once(entries, field: str, rule: str) -> None:
    """No key given by two entries: ``entries`` are (value, keys) per entry, ``field``
    an entry's field (``{}`` its index); a repeat names the entry that gave it first."""
    first: dict = {}
    for i, (value, keys) in enumerate(entries):
        for key in keys:
            j = first.setdefault(key, i)
            if j != i:
                raise InputError(field.format(i), value, f"is already given by entry {j} "
                                 f"({field.format(j).rsplit('.', 1)[0]}): {rule}")


def _reference(look_up, value, field: str) -> None:
    """``look_up(value)``, its error renamed to ``field``."""
    try:
        look_up(value)
    except InputError as exc:
        raise InputError(field, value, exc.allowed) from None


def task_from_dict(data: dict):
    """A :class:`~harsim_opt.posture.Task` from a ``[task]`` table."""
    from .posture import FootPlacement, HandTarget, Hold, Rest, Task

    if not isinstance(data, dict):
        raise InputError("task", data, "must be a table")
    fields = dict(data)
    for key, cls in (("targets", HandTarget), ("rests", Rest)):
        items = fields.get(key, [])
        if not isinstance(items, list):
            raise InputError(f"task.{key}", items, f"must be an array of tables ([[task.{key}]])")
        fields[key] = tuple(_build(cls, t, f"task.{key}[{i}]") for i, t in enumerate(items))
    if "hold" in fields:
        fields["hold"] = _build(Hold, fields["hold"], "task.hold")
    if "feet" in fields:
        fields["feet"] = _build(FootPlacement, fields["feet"], "task.feet")
    if isinstance(fields.get("strategy"), list):
        fields["strategy"] = tuple(fields["strategy"])
    return _build(Task, fields, "task")
