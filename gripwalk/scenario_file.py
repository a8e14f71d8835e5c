"""The scenario file: how a file's values are read and written in its sections (each
field's section, unit, allowed values and flag: :mod:`gripwalk.scenario_fields`).

A :class:`~gripwalk.scenario.Scenario` keeps its fields flat (``sc.period``,
``sc.replace(period=...)``, flat TOML files), and groups them here in the sections of a
scenario file, as MuJoCo's model file has ``option``, ``default`` and ``actuator``::

    [gait]
    period = 1.0
    trajectory = "quintic"

    [gripper]
    holding_force = 9.0

    [site]
    terrain = "itokawa.ply"
    gravity = "itokawa"

A section's table names its own fields only (and ``[gripper]``'s ``preset``, a flat
file's ``gripper = "spine"``: the preset's values, the file's keys on top); a flat key
and a section may be mixed in one file. :meth:`Scenario.section
<gripwalk.scenario.Scenario.section>` gives a section's values,
:meth:`Scenario.to_toml <gripwalk.scenario.Scenario.to_toml>` writes them by section,
and :func:`sections_table` is the reference table of the docs
(``docs/guide/scenario-file.md``), every field with its unit and what it allows.
The scenario's own checks (and its parts', which own most of them) are what refuse a
value; a test holds this table to them.
"""

from __future__ import annotations

from typing import Any

from gripwalk import moved
from gripwalk.errors import ConfigurationError
from gripwalk.scenario_fields import FIELDS, SECTION_OF, SECTION_TITLES, SECTIONS


def flatten(values: dict, source: str = "scenario") -> dict:
    """A scenario file's values with its section tables (``[gait]``, ...) flattened:
    each table's keys must be fields of that section.

    Raises:
        ConfigurationError: a key of a table that is not a field of its section (the
            message names its section, when it has one).
    """
    flat: dict = {}

    def put(field, value):
        spelled = field.replace("-", "_") if isinstance(field, str) else field
        if spelled in {k.replace("-", "_") if isinstance(k, str) else k for k in flat}:
            raise ConfigurationError(f"{source}: {spelled!r} is given twice")
        flat[field] = value

    for key, value in values.items():
        if key not in SECTIONS or not isinstance(value, dict):
            put(key, value)
            continue
        for name, inner in value.items():
            field = name.replace("-", "_") if isinstance(name, str) else name
            if (key, field) == ("gripper", "preset"):  # (the flat file's gripper = "...")
                field = "gripper"
            elif field not in SECTIONS[key]:
                home = SECTION_OF.get(field)
                where = f"; it is in [{home}]" if home else ""
                raise ConfigurationError(
                    f"{source}: [{key}] has no field {name!r}{where}; [{key}] holds "
                    + ", ".join(SECTIONS[key])
                )
            put(field, inner)
    return flat


def sections_table(scenario_class: type) -> str:
    """The docs' reference of the scenario file: one table a section, each field of
    ``scenario_class`` (:class:`~gripwalk.scenario.Scenario`) with its default, unit and
    allowed values (Markdown)."""
    from dataclasses import fields

    defaults = {f.name: f.default for f in fields(scenario_class)}
    docs = attribute_docs(scenario_class)
    out = []
    for section, names in SECTIONS.items():
        out += [f"### [{section}]: {SECTION_TITLES[section]}", ""]
        out += [
            "| field | default | unit | allowed | what it is |",
            "| --- | --- | --- | --- | --- |",
        ]
        for name in names:
            info = FIELDS[name]
            what = _markdown(" ".join(docs.get(name, "").split())).replace("|", "\\|")
            default = defaults[name]
            shown = "None" if default is None else f"`{default!r}`".replace("|", "\\|")
            out.append(f"| `{name}` | {shown} | {info.unit or '-'} | {info.text()} | {what} |")
        out.append("")
    return "\n".join(out)


def attribute_docs(cls: type) -> dict[str, str]:
    """The ``Attributes:`` section of a Google-style class docstring, by attribute
    (``"kp, kd: PD gains"`` gives both the text)."""
    doc = cls.__doc__ or ""
    if "Attributes:" not in doc:
        return {}
    out: dict[str, str] = {}
    names: list[str] = []
    indent = None  # of the attribute lines; deeper lines continue the one above
    for line in doc.split("Attributes:", 1)[1].splitlines()[1:]:
        stripped = line.strip()
        if not stripped:
            break
        depth = len(line) - len(line.lstrip())
        indent = depth if indent is None else indent
        head, colon, text = stripped.partition(": ")
        if depth <= indent and colon and all(n.strip().isidentifier() for n in head.split(",")):
            names = [n.strip() for n in head.split(",")]
            for name in names:
                out[name] = text
        else:
            for name in names:
                out[name] += " " + stripped
    return out


def coerce_value(key: str, value: Any, annotation: str, source: str) -> Any:
    """A value read from a scenario file, checked against its field's annotation
    (``"float | None"``, ``"tuple[int, ...]"``, ...): a number, a flag, a string or
    an array (or the command line's text of one, ``"1,3,4,2"``).

    Raises:
        ConfigurationError: a value of another type (naming ``key`` and ``source``).
    """

    def wrong(expected: str) -> ConfigurationError:
        return ConfigurationError(
            f"{source}: key {key!r} must be {expected}, got {type(value).__name__} {value!r}"
        )

    text = str(annotation)
    if value is None and "None" in text:  # an optional field left unset (to_dict writes None)
        return None
    if text.startswith("tuple"):
        if isinstance(value, str):  # as on the command line: "moon", "1,3,4,2"
            parsed = numbers_from_text(value)
            if parsed is None and key == "gravity":
                return value  # a preset name: the scenario checks it and lists them
            if parsed is None:
                raise wrong("an array, or numbers separated by commas")
            value = parsed
        if not isinstance(value, (list, tuple)):
            raise wrong("an array")
        if "int" in text and not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise wrong("an array of integers")
        if "float" in text and not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise wrong("an array of numbers")
        return tuple(value)
    if text.startswith("bool"):
        if not isinstance(value, bool):
            raise wrong("true or false")
        return value
    if text.startswith("int"):
        if not isinstance(value, int) or isinstance(value, bool):
            raise wrong("an integer")
        return value
    if text.startswith("float"):
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise wrong("a number")
        try:
            return float(value)
        except OverflowError:  # an integer too large for a float
            raise wrong("a number in the range of a float") from None
    if text.startswith("str"):
        if not isinstance(value, str):
            raise wrong("a string")
        return value
    return value


def numbers_from_text(text: str) -> list[int | float] | None:
    """Numbers separated by commas, as the command line writes them ("1,3,4,2",
    "0,0,-1.62", or the TOML array "[0, 0, -1.62]"); None when that is not what it is.
    Integers stay integers."""
    body = text.strip()
    if body.startswith("[") and body.endswith("]"):
        body = body[1:-1]
    out: list[int | float] = []
    for part in body.split(","):
        part = part.strip()
        try:
            out.append(int(part))
        except ValueError:
            try:
                out.append(float(part))
            except ValueError:
                return None
    return out


def toml_value(value: Any) -> str:
    """A value as TOML text: a bool, a string (escaped), a list, a number."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + "".join(_toml_char(c) for c in value) + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, float):  # numpy floats too, whose repr is not TOML
        return repr(float(value))
    if isinstance(value, int):
        return repr(int(value))
    return repr(value)


_TOML_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def _toml_char(char: str) -> str:
    """One character of a TOML basic string, escaped where TOML requires it."""
    if char in _TOML_ESCAPES:
        return _TOML_ESCAPES[char]
    if ord(char) < 0x20 or ord(char) == 0x7F:
        return f"\\u{ord(char):04X}"
    return char


def _markdown(text: str) -> str:
    """A docstring's reST in Markdown: ``:data:`~a.b.C``` as ```C```, ````x```` as ```x```."""
    import re

    text = re.sub(r":\w+:`~?([^`]*)`", lambda m: f"`{m.group(1).split('.')[-1]}`", text)
    return text.replace("``", "`")


#: The markers between which ``docs/guide/scenario-file.md`` holds :func:`sections_table`.
TABLE_MARKERS = ("<!-- the sections' table: begin -->", "<!-- the sections' table: end -->")


def with_table(page: str, scenario_class: type) -> str:
    """``page`` (Markdown) with :func:`sections_table` between :data:`TABLE_MARKERS`."""
    begin, end = TABLE_MARKERS
    head, _, rest = page.partition(begin)
    _, _, tail = rest.partition(end)
    return f"{head}{begin}\n\n{sections_table(scenario_class)}\n{end}{tail}"


def __getattr__(name: str) -> object:
    # the fields' table and the presets' names, in gripwalk.scenario_fields since 0.2
    return moved.moved_name(__name__, name)
