"""Reference tables generated from the code at build time, not copied by hand.

Directives:

``ctrsim-scenario-keys``
    every key of a scenario file, table by table, from the dataclasses the strict TOML
    reader fills (``ctrsim.scenario.Scenario`` and its tables): the key, its type (the
    reader's ``kind`` and ``choices``), its unit and doc (``unit`` and ``doc`` in the
    field's metadata, else the comment beside the field in the source), its default, and
    the bounds that validation enforces, found by asking the validator itself: each
    number is set to a few probe values on a built-in scenario and the problems that name
    the key are shown.
``ctrsim-generator-params``
    the parameters of ``ctrsim.generate.random_scenario`` from ``GeneratorParams``.
``ctrsim-cli``
    every command and option of ``ctrsim`` from its argparse parser
    (``ctrsim.cli.main.build_parser``).
``ctrsim-metrics``
    the keys of ``metrics.json`` as a real run reports them (a short 2D and a short 3D
    run), their units, meanings and whether they cover every step from the metric table
    (``ctrsim.results.metric_table``); the build fails when
    a key has none, or a meaning names a key no run reports.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import textwrap
import typing
import warnings
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Parser
from docutils.utils import new_document
from sphinx.util.docutils import SphinxDirective

# --------------------------------------------------------------------------- helpers


def _rst_table(header: list[str], rows: list[list[str]], widths: str = "auto") -> list[str]:
    """An RST list-table, each cell one line of inline RST."""
    out = [".. list-table::", "   :header-rows: 1", f"   :widths: {widths}", ""]
    for row in [header, *rows]:
        out.append(f"   * - {row[0] or ' '}")
        out.extend(f"     - {cell or ' '}" for cell in row[1:])
    return [*out, ""]


def _literal(text: str) -> str:
    """Inline RST literal of any text (backquotes cannot occur inside one)."""
    text = str(text).replace("`", "'")
    return f"``{text}``" if text.strip() else ""


def _escape(text: str) -> str:
    """Plain text safe as inline RST."""
    return re.sub(r"([*`|_\\])", r"\\\1", str(text))


class _Generated(SphinxDirective):
    """Parse the generated RST lines in place of the directive."""

    has_content = False

    def lines(self) -> list[str]:  # pragma: no cover - overridden
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        # parsed as reStructuredText whatever the page's own markup (MyST pages too)
        document = new_document("<ctrsim-docs>", self.state.document.settings)
        document.reporter = self.state.document.reporter
        Parser().parse("\n".join(self.lines()) + "\n", document)
        return list(document.children)


# --------------------------------------------------------------------- scenario keys

_KIND_TYPES = {
    "float": "number",
    "integer": "integer",
    "vec2": "[x, y]",
    "points": "list of [x, y]",
    "floats": "list of numbers",
    "timed_points": "list of [t, x, y]",
}


def _field_comments(cls: type) -> dict[str, str]:
    """The comment beside each field of a dataclass (or on the lines just above it)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    found: dict[str, str] = {}
    above: list[str] = []
    for line in source.splitlines():
        stripped = line.strip()
        if stripped.startswith("#"):
            above.append(stripped.lstrip("# ").strip())
            continue
        m = re.match(r"^\s+(\w+)\s*:", line)
        comment = line.split("#", 1)[1] if "#" in line else ""
        comment = re.sub(r"\bfmt: skip\b", "", comment).strip(" ;")
        if m:
            found[m.group(1)] = " ".join([*above, comment]).strip()
        above = []
    return found


def _type_of(f: dataclasses.Field) -> str:
    meta = f.metadata
    kind = meta.get("kind")
    if kind in ("choice", "slot"):
        from ctrsim.registry import names

        choices = meta["choices"] if kind == "choice" else names(meta["slot"])
        return "one of " + ", ".join(f'``"{c}"``' for c in choices)
    if kind in _KIND_TYPES:
        return _KIND_TYPES[kind]
    return "string" if f.type in (str, "str") else str(f.type)


def _default_of(f: dataclasses.Field) -> str:
    if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
        return "required"
    value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
    if value is None:
        return "not set"
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, str):
        return _literal(f'"{value}"')
    return _literal(value)


# built-in scenarios on which a key can be probed: the 3D keys need a 3D scenario, the
# fixed-wing keys a fixed-wing one; any other key is probed on paper-fig1
_PROBE_BASES = ("paper-fig1", "paper-fig3", "fixed-wing-fig1", "phase-lock-fig1")
_PROBES = (-1.0, 0.0, 1.0, 1e9)


def _scrub(message: str, path: str) -> str:
    """A validation problem as a bound: the key and the probed value left out, and the
    numbers of the probe scenario's other keys dropped."""
    rest = re.sub(r"^\[\d+\]", "", message[len(path) :]).lstrip()
    text = re.sub(r"^=\s*\S+\s*", "", rest) if rest.startswith("=") else f"{path} {rest}"
    text = re.sub(r"\s=\s-?[\d.]+(?:e[-+]?\d+)?", "", text)  # "= 0.1" of another key
    text = re.sub(r"^is \S+ cells; ", "", text)
    text = re.sub(r"\(an integer[^)]*\)", "", text)
    return text.strip()


def _bounds(table: str, f: dataclasses.Field, owner: dict[str, str] | None = None) -> list[str]:
    """What validation says about the key at the probe values (distinct messages); a
    slot module's key is probed with owner (its slot key set to the module's name)."""
    if f.metadata.get("bounds"):
        return [str(f.metadata["bounds"])]
    kind = f.metadata.get("kind")
    if kind not in ("float", "integer") or table == "obstacles":
        return []
    import ctrsim
    from ctrsim.scenario import with_overrides

    path = f"{table}.{f.name}"
    bases = [ctrsim.load_scenario(b) for b in _PROBE_BASES]
    if owner:
        bases = [with_overrides(s, owner) for s in bases if _accepts(s, owner)]
        used = bases
    else:
        used = [s for s in bases if getattr(getattr(s, table), f.name) is not None]
    first: list[str] | None = None
    for scenario in used + [s for s in bases if s not in used]:
        found = _probe(scenario, path, kind)
        if any("only meaningful" not in b for b in found):
            return found
        first = found if first is None else first
    return first or []


def _accepts(scenario: Any, changes: dict[str, str]) -> bool:
    """Whether scenario validates with changes (a slot module its keys can be probed on)."""
    import ctrsim
    from ctrsim.scenario import with_overrides

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with_overrides(scenario, changes)
    except ctrsim.ScenarioError:
        return False
    return True


def _probe(scenario: Any, path: str, kind: str) -> list[str]:
    """The distinct problems that validation names path with at the probe values."""
    import ctrsim
    from ctrsim.scenario import with_overrides

    found: list[str] = []
    for probe in _PROBES:
        value: Any = int(probe) if kind == "integer" else probe
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with_overrides(scenario, {path: value})
        except ctrsim.ScenarioError as exc:
            for problem in exc.problems:
                if problem.startswith(path):
                    bound = _scrub(problem, path)
                    if bound and bound not in found:
                        found.append(bound)
    return found


def _tables() -> list[tuple[str, type, str]]:
    """(TOML table, dataclass, how it appears) for every table of a scenario file."""
    from ctrsim.scenario import OPTIONAL_TABLES, Scenario

    hints = typing.get_type_hints(Scenario)
    out = []
    for f in dataclasses.fields(Scenario):
        hint = hints[f.name]
        args = typing.get_args(hint)
        if dataclasses.is_dataclass(hint):
            how = "optional table" if f.name in OPTIONAL_TABLES else "required table"
            out.append((f.name, hint, how))
        elif args and dataclasses.is_dataclass(args[0]):
            out.append((f.name, args[0], "array of tables, zero or more"))
    return out


class ScenarioKeys(_Generated):
    """The ``ctrsim-scenario-keys`` directive."""

    def lines(self) -> list[str]:
        from ctrsim.scenario import Scenario

        hints = typing.get_type_hints(Scenario)
        top = [
            [_literal(f.name), "string", "", _default_of(f), "", ""]
            for f in dataclasses.fields(Scenario)
            if hints[f.name] is str
        ]
        out = ["Top level", "---------", ""]
        header = ["key", "type", "unit", "default", "bounds (from validation)", "doc"]
        out += _rst_table(header, top, "14 10 6 8 30 32")
        for table, cls, how in _tables():
            title = f"[[{table}]]" if how.startswith("array") else f"[{table}]"
            comments = _field_comments(cls)
            article = "An" if how[0] in "aeiou" else "A"
            summary = _escape(_first_line(cls))
            out += [title, "-" * len(title), "", f"{article} {how}. {summary}", ""]
            rows = []
            for f in dataclasses.fields(cls):
                meta = f.metadata
                if meta.get("kind") == "params":
                    rows += _slot_rows(table, cls)
                    continue
                doc = meta.get("doc") or comments.get(f.name, "")
                bounds = "; ".join(_bounds(table, f))
                rows.append([_literal(f.name), _type_of(f), _escape(meta.get("unit", "")),
                             _default_of(f), _escape(bounds), _escape(doc)])  # fmt: skip
            out += _rst_table(header, rows, "14 10 6 8 30 32")
        return out


def _slot_rows(table: str, cls: type) -> list[list[str]]:
    """The rows of a slot's own keys: each module's Params fields (ctrsim.registry), valid
    only with the slot key naming that module."""
    from ctrsim.registry import SLOTS

    slot = next(f for f in dataclasses.fields(cls) if f.metadata.get("kind") == "slot")
    rows = []
    for module in SLOTS[slot.metadata["slot"]]:
        owner = {f"{table}.{slot.name}": module.NAME}
        for f in dataclasses.fields(module.Params):
            doc = f'{f.metadata["doc"]} (with {table}.{slot.name} = ``"{module.NAME}"``)'
            bounds = "; ".join(_bounds(table, f, owner))
            rows.append([_literal(f.name), _type_of(f), _escape(f.metadata.get("unit", "")),
                         _default_of(f), _escape(bounds), doc])  # fmt: skip
    return rows


def _first_line(obj: Any) -> str:
    doc = inspect.getdoc(obj) or ""
    return " ".join(doc.split("\n\n")[0].split())


class GeneratorParamsTable(_Generated):
    """The ``ctrsim-generator-params`` directive."""

    def lines(self) -> list[str]:
        from ctrsim.generate import GeneratorParams

        comments = _field_comments(GeneratorParams)
        rows = [[_literal(f.name), _default_of(f), _escape(comments.get(f.name, ""))]
                for f in dataclasses.fields(GeneratorParams)]  # fmt: skip
        return _rst_table(["parameter", "default", "doc"], rows, "20 20 60")


# ------------------------------------------------------------------------------- CLI


def _option_row(action: argparse.Action) -> list[str] | None:
    if isinstance(action, argparse._HelpAction):
        return None
    if action.option_strings:
        name = ", ".join(action.option_strings)
        if action.nargs != 0:
            metavar = action.metavar or action.dest.upper()
            name += f" {metavar if isinstance(metavar, str) else ' '.join(metavar)}"
    else:
        name = action.metavar or action.dest
    default = action.default
    shown = ""
    if action.option_strings and action.nargs != 0 and default not in (None, argparse.SUPPRESS, []):
        shown = _literal(default)
    choices = ", ".join(_literal(c) for c in action.choices) if action.choices else ""
    help_text = (action.help or "") % {"default": default, "prog": "ctrsim"}
    return [_literal(name), _escape(help_text), shown, choices]


class CliReference(_Generated):
    """The ``ctrsim-cli`` directive."""

    def lines(self) -> list[str]:
        from ctrsim.cli.main import build_parser

        parser = build_parser()
        parser.prog = "ctrsim"
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        helps = {a.dest: a.help for a in sub._choices_actions}
        out = ["::", "", *textwrap.indent(parser.format_usage(), "   ").splitlines(), ""]
        for name, command in sub.choices.items():
            title = f"ctrsim {name}"
            out += [title, "-" * len(title), ""]
            text = command.description or helps.get(name) or ""
            if text:
                out += [_escape(" ".join(text.split())), ""]
            usage = command.format_usage().replace("usage: ", "", 1)
            out += ["::", "", *textwrap.indent(usage, "   ").splitlines(), ""]
            rows = [r for r in map(_option_row, command._actions) if r]
            if rows:
                out += _rst_table(["argument", "meaning", "default", "choices"], rows,
                                  "24 52 12 12")  # fmt: skip
            if command.epilog:
                out += [_escape(" ".join(command.epilog.split())), ""]
        return out


# --------------------------------------------------------------------------- metrics


def _metric_keys() -> list[str]:
    """The keys of metrics() of a short 2D run and of a short 3D run, in their order."""
    import ctrsim
    from ctrsim.scenario import with_overrides

    keys: list[str] = []
    for base in ("paper-fig1", "paper-fig3"):
        scenario = with_overrides(ctrsim.load_scenario(base), {"sim.t_max": 2.0})
        for key in ctrsim.simulate(scenario).metrics():
            if key not in keys:
                keys.append(key)
    return keys


def _spec_links(text: str) -> str:
    return re.sub(r"SPEC (R\d+[a-z]?)", lambda m: f":ref:`SPEC {m[1]} <spec-{m[1].lower()}>`",
                  text)  # fmt: skip


class MetricsTable(_Generated):
    """The ``ctrsim-metrics`` directive."""

    def lines(self) -> list[str]:
        from ctrsim.results.metric_table import BY_NAME, METRICS

        keys = _metric_keys()
        missing = [k for k in keys if k not in BY_NAME]
        stale = [m.name for m in METRICS if m.name not in keys]
        if missing or stale:
            raise self.error(f"metrics of no table row: {missing}; rows of no metric: "
                             f"{stale} (ctrsim/results/metric_table.py)")  # fmt: skip
        rows = [[_literal(k), _escape(BY_NAME[k].unit), "yes" if BY_NAME[k].streamed else "",
                 _spec_links(BY_NAME[k].doc)] for k in keys]  # fmt: skip
        return _rst_table(["metric", "unit", "every step", "meaning"], rows, "22 8 8 62")


_CITATION = re.compile(r"SPEC (R\d+[a-z]?(?:-3Db?)?|section \d+)\b")


def link_spec_citations(app: Any, what: str, name: str, obj: Any, options: Any,
                        lines: list[str]) -> None:  # fmt: skip
    """In docstrings, each ``SPEC R5`` or ``SPEC section 6`` becomes a link to its anchor
    on the specification page (not inside literals or doctest lines)."""
    for k, line in enumerate(lines):
        if line.lstrip().startswith((">>>", "...")):
            continue
        parts = line.split("``")
        for j in range(0, len(parts), 2):  # outside ``literals``
            parts[j] = _CITATION.sub(
                lambda m: f":ref:`SPEC {m[1]} <spec-{m[1].lower().replace(' ', '-')}>`",
                parts[j],
            )
        lines[k] = "``".join(parts)


def setup(app: Any) -> dict[str, Any]:
    app.connect("autodoc-process-docstring", link_spec_citations)
    app.add_directive("ctrsim-scenario-keys", ScenarioKeys)
    app.add_directive("ctrsim-generator-params", GeneratorParamsTable)
    app.add_directive("ctrsim-cli", CliReference)
    app.add_directive("ctrsim-metrics", MetricsTable)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
