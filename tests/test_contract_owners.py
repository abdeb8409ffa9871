"""Every log kind and every exit code has one owner (`swarmot/log_kinds.py`,
`swarmot/exit_codes.py`) and is written nowhere else as a literal.

Read from the AST of every module of `swarmot/`, `benchmarks/` and `tests/`: a record written with a
string for its kind (`Record("dropout", ...)`, `journal.write("exit", ...)`), a record's
"kind" compared with a string, or an exit decided, returned or compared as a bare number
would let the writer and its readers drift apart, as `drill/checker.py` and `process.py`
once depended on kinds that `core.py` spelled out itself.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from swarmot.exit_codes import COMPANION, RUN, ExitCode, describe
from swarmot.log_kinds import LogKind

REPO = Path(__file__).resolve().parents[1]
OWNERS = {"swarmot/log_kinds.py", "swarmot/exit_codes.py"}
KIND_VALUES = {k.value for k in LogKind}
# The codes whose meaning is ours (0 and 1 are every program's success and failure, and
# `return 0` / `return 1` read as that everywhere; 2 is argparse's own usage error).
OWN_CODES = {int(c) for c in ExitCode} - {0, 1, 2}


SELF = "tests/test_contract_owners.py"  # its own detectors' examples are literals on purpose
SIMULATOR = ("sitl/", "tests/sitl/")  # the simulator stands alone: its exits are its own (and it writes no log)


def modules() -> list[Path]:
    """Every module of ours that writes or reads a companion log or an exit status, tests included."""
    return sorted(p for folder in ("swarmot", "benchmarks", "tests") for p in (REPO / folder).rglob("*.py")
                  if p.relative_to(REPO).as_posix() not in OWNERS | {SELF}
                  and not p.relative_to(REPO).as_posix().startswith(SIMULATOR))


def _strings(node: ast.AST) -> list[str]:
    """The string literals of an expression that is a string, or a tuple/list/set of them."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [s for elt in node.elts for s in _strings(elt)]
    return []


def _is_kind_field(node: ast.AST) -> bool:
    """`r["kind"]`, `r.get("kind")` or a variable named `kind`."""
    if isinstance(node, ast.Subscript):
        return _strings(node.slice) == ["kind"]
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get":
        return bool(node.args) and _strings(node.args[0]) == ["kind"]
    return False


def _call_name(node: ast.Call) -> str:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def kind_literals(tree: ast.AST) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and node.args and _call_name(node) in ("Record", "write"):
            found += [(node.lineno, s) for s in _strings(node.args[0]) if s in KIND_VALUES]
        elif isinstance(node, ast.Compare) and any(_is_kind_field(x) for x in (node.left, *node.comparators)):
            for side in (node.left, *node.comparators):
                found += [(node.lineno, s) for s in _strings(side) if s in KIND_VALUES]
        elif isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if key is not None and _strings(key) == ["kind"]:
                    found += [(node.lineno, s) for s in _strings(value) if s in KIND_VALUES]
    return found


def _ints(node: ast.AST) -> list[int]:
    if isinstance(node, ast.Constant) and isinstance(node.value, int) and not isinstance(node.value, bool):
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [i for elt in node.elts for i in _ints(elt)]
    return []


def _names_a_code(node: ast.AST) -> bool:
    text = ast.unparse(node).lower()
    return "code" in text or "exit" in text or "returncode" in text


def exit_literals(tree: ast.AST) -> list[tuple[int, int]]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Return) and node.value is not None:
            found += [(node.lineno, i) for i in _ints(node.value) if i in OWN_CODES]
        elif isinstance(node, ast.Call) and _call_name(node) in ("Exit", "_exit_later", "exit", "SystemExit"):
            if node.args:
                found += [(node.lineno, i) for i in _ints(node.args[0]) if i in OWN_CODES]
        elif isinstance(node, ast.Compare) and any(_names_a_code(x) for x in (node.left, *node.comparators)):
            for side in (node.left, *node.comparators):
                found += [(node.lineno, i) for i in _ints(side) if i in OWN_CODES]
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if node.value is not None and any(_names_a_code(t) for t in targets):
                found += [(node.lineno, i) for i in _ints(node.value) if i in OWN_CODES]
    return found


@pytest.mark.parametrize("path", modules(), ids=lambda p: p.relative_to(REPO).as_posix())
def test_no_log_kind_or_exit_code_is_written_as_a_literal(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    kinds = kind_literals(tree)
    codes = exit_literals(tree)
    assert not kinds, f"log kinds written as strings (use swarmot.log_kinds.LogKind): {kinds}"
    assert not codes, f"exit codes written as numbers (use swarmot.exit_codes.ExitCode): {codes}"


def test_the_checks_find_what_they_look_for():
    """The detectors above find the patterns they forbid (else the test above proves nothing)."""
    bad = ast.parse('Record("dropout", {})\nif r.get("kind") == "state": pass\njournal.write("exit", {})\n'
                    'x = {"kind": "boot"}\nok = r["kind"] in ("resume", "start")\n')
    assert sorted(kind_literals(bad)) == [(1, "dropout"), (2, "state"), (3, "exit"), (4, "boot"), (5, "resume"),
                                          (5, "start")]
    bad_codes = ast.parse("def f():\n    return 3\nExit(9, 'x')\nif self._exit.code in (0, 130): pass\n"
                          "exit_code = 6\n")
    assert sorted(exit_literals(bad_codes)) == [(2, 3), (3, 9), (4, 130), (5, 6)]
    good = ast.parse('Record(LogKind.DROPOUT, {})\nif r.get("kind") == LogKind.STATE: pass\nreturn_ = 0\n')
    assert not kind_literals(good) and not exit_literals(good)


def test_a_kind_is_its_own_json_text():
    import json

    assert json.dumps({"kind": LogKind.FINAL_STATE}) == '{"kind": "final_state"}'
    assert {"kind": "dropout"}["kind"] == LogKind.DROPOUT


def test_the_help_tables_are_generated_from_the_codes():
    from swarmot.cli import build_parser

    for name, table in (("companion", COMPANION), ("run", RUN)):
        parser = build_parser([name, "--help"])
        sub = next(a for a in parser._actions if a.dest == "command").choices[name]
        help_text = sub.format_help()
        for code, meaning in table.items():
            assert f"  {int(code):<4} {meaning.split()[0]}" in help_text, (name, code)
        assert describe(table).splitlines()[0] in help_text
