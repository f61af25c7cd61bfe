"""The documents' code blocks do what they say: every block of README.md, docs/,
benchmarks/README.md and examples/unicycle/README.md is run or validated by the project's own
readers.

- ``toml``: read by the reader of its kind (a scenario file by ``load_scenario_file``, a sweep
  file by ``load_sweep``, a tolerance file by ``load_tolerances``, a ``pyproject.toml``
  fragment against the plugin group's form);
- ``sh``: each command checked by the rule for its program; ``ddxval ...`` parsed by the
  command's own argparse parser, and the read-only subcommands whose files exist run for real;
- ``python``: every block of a document executed in order in one namespace (as a notebook
  runs), in a temporary directory;
- ``text``: output shown to the reader, not run.

A block of any other language fails: nothing shown to a reader as code goes unchecked.
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
import re
import shlex
import shutil
import sys
import tomllib
import types
from collections.abc import Iterator
from dataclasses import dataclass
from importlib.util import find_spec
from pathlib import Path

import pytest

from ddxval.compare import cli
from ddxval.compare.inputs.robot_toml import robot_toml
from ddxval.compare.inputs.scenario_file import load_scenario_file
from ddxval.compare.pipeline.tolerances import load_tolerances
from ddxval.compare.simulators import GROUP, SIMULATORS_VARIABLE, registered, unregister
from ddxval.compare.sweeps.spec import load_sweep
from ddxval.mjcf.importer import import_mjcf

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCUMENTS = [README, ROOT / "benchmarks" / "README.md", ROOT / "examples/unicycle/README.md",
             *sorted((ROOT / "docs").rglob("*.md"))]
LANGUAGES = ("sh", "toml", "python", "text")
FENCE = re.compile(r"^(?P<indent>[ ]*)(?P<fence>```+|~~~+)\s*(?P<language>[\w+-]*)\s*$")
ENVIRONMENT = {"DDXVAL_SIMULATORS", "DDXVAL_DISABLE_PLUGIN_AUTOLOAD", "DDXVAL_MUJOCO_THREADS"}
"""Variables a documented command may set: the ones ddxval reads."""
CHEAP_COMMANDS = {"list", "equations", "export-mjcf"}
"""``ddxval`` subcommands run for real when every file they name exists: read-only, seconds."""
REPOSITORY_FOLDERS = ("compare/", "examples/", "benchmarks/", "mjcf/", "docs/", "reference/")


@dataclass(frozen=True)
class Block:
    """A fenced code block: where it starts (1-based line of its fence), language, text."""

    path: Path
    line: int
    language: str
    text: str

    def __str__(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def code_blocks(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown file, indented ones (in list items) dedented."""
    blocks: list[Block] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    opened: tuple[int, str, str, str] | None = None
    body: list[str] = []
    for number, line in enumerate(lines, start=1):
        match = FENCE.match(line)
        if opened is None:
            if match:
                opened = (number, match["indent"], match["fence"], match["language"])
                body = []
            continue
        start, indent, fence, language = opened
        if line.strip() == fence:
            blocks.append(Block(path, start, language, "\n".join(body) + "\n"))
            opened = None
        else:
            body.append(line.removeprefix(indent))
    assert opened is None, f"{path}: the block at line {opened[0]} is never closed"
    return blocks


ALL_BLOCKS = [block for path in DOCUMENTS for block in code_blocks(path)]


def _blocks(language: str) -> list[Block]:
    return [block for block in ALL_BLOCKS if block.language == language]


def test_the_documents_have_blocks_of_known_languages() -> None:
    assert len(DOCUMENTS) > 10 and ALL_BLOCKS
    unknown = [f"{block} ({block.language or 'no language'})" for block in ALL_BLOCKS
               if block.language not in LANGUAGES]  # fmt: skip
    assert not unknown, f"blocks no test runs: {unknown}"


# --- TOML -------------------------------------------------------------------------------------


def _check_pyproject_fragment(document: dict[str, object]) -> None:
    """An entry-point declaration of a simulator plugin, the form ``compare.simulators`` reads."""
    points = document["project"]["entry-points"]  # type: ignore[index]
    assert set(points) == {GROUP}, f"entry points of another group than {GROUP}"
    for name, target in points[GROUP].items():
        assert re.fullmatch(r"\w+", name), name
        assert re.fullmatch(r"[\w.]+:\w+", target), target


DOC_ROBOTS = {"my_robot.xml": "planar_dcmotors.xml", "servo_robot.toml": "velocity_cylinders.xml"}
"""The robots the documents' scenario blocks name, made beside them from the test robots (an
MJCF copied, a robot file imported)."""


def _doc_robots(folder: Path) -> None:
    for name, robot in DOC_ROBOTS.items():
        source = ROOT / "tests" / "robots" / robot
        if name.endswith(".xml"):
            shutil.copy(source, folder / name)
        else:
            (folder / name).write_text(robot_toml(*_imported(source)), encoding="utf-8")


def _imported(source: Path) -> tuple[object, dict[str, str]]:
    imported = import_mjcf(source)
    return imported.robot, imported.sources


@pytest.mark.parametrize("block", _blocks("toml"), ids=str)
def test_toml_block_is_valid(block: Block, tmp_path: Path) -> None:
    document = tomllib.loads(block.text)
    _doc_robots(tmp_path)
    path = tmp_path / "block.toml"
    path.write_text(block.text, encoding="utf-8")
    if "scenario" in document:
        assert load_scenario_file(path)
    elif "sweep" in document:
        assert load_sweep(path).size >= 1
    elif "project" in document:
        _check_pyproject_fragment(document)
    elif "simulator" in document:
        assert load_tolerances(path).source
    else:
        pytest.fail(f"{block}: a TOML block of no kind the project reads: {sorted(document)}")


# --- shell ------------------------------------------------------------------------------------


def commands(text: str) -> Iterator[list[str]]:
    """Each command of a shell block: continued lines joined, ``&&`` chains split, comments and
    blank lines left out, environment assignments kept at the front."""
    joined = re.sub(r"\\\n", " ", text)
    for line in joined.splitlines():
        words = shlex.split(line, comments=True)
        while words:
            cut = words.index("&&") if "&&" in words else len(words)
            yield words[:cut]
            words = words[cut + 1 :]


def _program(words: list[str]) -> tuple[str, list[str]]:
    """The program (without a ``.venv/bin/`` prefix) and its arguments, the environment
    assignments in front checked and dropped."""
    while "=" in words[0] and not words[0].startswith("-"):
        name = words.pop(0).split("=", 1)[0]
        assert name in ENVIRONMENT, f"a variable ddxval does not read: {name}"
    program = words[0]
    for prefix in (".venv/bin/", ".venv-drake/bin/"):
        program = program.removeprefix(prefix)
    return program, words[1:]


def _repository_paths(arguments: list[str]) -> list[str]:
    """The arguments naming files of this repository (relative to its root)."""
    values = [a.split("=", 1)[-1] for a in arguments]
    return [v for v in values if v.startswith(REPOSITORY_FOLDERS) or v == ".ci/run"]


def _check_ddxval(arguments: list[str], capsys: pytest.CaptureFixture[str],
                  monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    parser = cli.build_parser()
    try:
        args = parser.parse_args(arguments)
    except SystemExit as exit_:
        out = capsys.readouterr()
        assert exit_.code == 0 and arguments == ["--version"], out.err
        return
    for path in _repository_paths(arguments):
        assert (ROOT / path).exists(), f"no such file: {path}"
    files = [*getattr(args, "file", []), getattr(args, "out", None) or ""]
    if args.command in CHEAP_COMMANDS and all(Path(f).is_file() for f in files if f):
        loaded = os.environ.get(SIMULATORS_VARIABLE)  # main() exports its --simulator specs
        monkeypatch.setenv(SIMULATORS_VARIABLE, loaded or "")  # restored after the test
        assert cli.main(arguments) == cli.EXIT_OK
        assert capsys.readouterr().out


def _declared_options(script: Path) -> set[str]:
    """The ``--options`` a script's argparse parser declares, read from its source."""
    options = set()
    for node in ast.walk(ast.parse(script.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument":
            options |= {a.value for a in node.args if isinstance(a, ast.Constant)}
    return options


def _check_python(arguments: list[str]) -> None:
    if arguments[0] == "-m":
        module = arguments[1]
        if module == "venv":
            assert arguments[2:] in ([".venv"], [".venv-drake"]), arguments
        elif module == "pytest":
            for path in arguments[2:]:
                assert (ROOT / path).exists(), path
        else:
            assert find_spec(module) is not None, f"no module {module}"
            for path in _repository_paths(arguments[2:]):
                assert (ROOT / path).exists(), path
        return
    script = ROOT / arguments[0]
    assert script.is_file() and script.parent.name == "benchmarks", arguments[0]
    declared = _declared_options(script)
    for argument in arguments[1:]:
        if argument.startswith("--"):
            assert argument.split("=", 1)[0] in declared, f"{script.name} has no {argument}"


def _extras(project: Path) -> set[str]:
    document = tomllib.loads((project / "pyproject.toml").read_text(encoding="utf-8"))
    return set(document["project"].get("optional-dependencies", {}))


def _check_pip(arguments: list[str]) -> None:
    assert arguments[0] == "install", arguments
    targets = [a for a in arguments[1:] if not a.startswith("-")]
    assert targets, arguments
    for target in targets:
        match = re.fullmatch(r"(?P<path>[./\w-]+?)(\[(?P<extras>[\w,]+)\])?", target)
        assert match, f"not a path with extras: {target}"
        project = (ROOT / match["path"]).resolve()
        assert (project / "pyproject.toml").is_file(), f"no project at {match['path']}"
        wanted = set((match["extras"] or "").split(",")) - {""}
        assert wanted <= _extras(project), f"{target}: extras {wanted - _extras(project)} unknown"


def _check_apt(arguments: list[str]) -> None:
    assert arguments[0] == "install", arguments
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    for package in (a for a in arguments[1:] if not a.startswith("-")):
        assert package in ci, f"{package}: a system package .ci/run does not install"


def _check_mkdocs(arguments: list[str]) -> None:
    assert arguments[0] in ("build", "serve"), arguments
    assert (ROOT / "mkdocs.yml").is_file()


def _check_bash(arguments: list[str]) -> None:
    assert arguments == [".ci/run"], arguments
    assert (ROOT / ".ci" / "run").is_file()


SHELL_RULES = {"python": _check_python, "python3": _check_python, "python3.12": _check_python,
               "pip": _check_pip,
               "apt-get": _check_apt, "mkdocs": _check_mkdocs, "bash": _check_bash}  # fmt: skip
"""Programs a documented command may run, each with the check of its arguments."""


@pytest.mark.parametrize("block", _blocks("sh"), ids=str)
def test_shell_block_commands_are_valid(
    block: Block, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    monkeypatch.chdir(tmp_path)  # a command run for real writes nothing into the repository
    ran = list(commands(block.text))
    assert ran, f"{block}: an empty shell block"
    for words in ran:
        program, arguments = _program(list(words))
        assert arguments or program == "ddxval", f"{block}: {words}"
        if program == "ddxval":
            _check_ddxval(arguments, capsys, monkeypatch)
        else:
            assert program in SHELL_RULES, f"{block}: no rule checks {program!r} ({words})"
            SHELL_RULES[program](arguments)


def test_readme_quick_start_is_two_commands_and_ci_runs_its_tests() -> None:
    text = README.read_text(encoding="utf-8")
    quick = text.split("## Quick start", 1)[1]
    first = next(block for block in code_blocks(README) if block.text in quick)
    lines = [line for line in first.text.splitlines() if line.strip()]
    assert len(lines) == 2, lines
    setup, test = lines
    assert setup.startswith("python3 -m venv .venv && ") and setup.endswith("ddxval run")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert f"\n{test}\n" in ci, f".ci/run does not run the README's test command {test!r}"
    assert "mkdocs build --strict" in ci


# --- Python -----------------------------------------------------------------------------------


PYTHON_DOCUMENTS = sorted({block.path for block in _blocks("python")})


@pytest.mark.parametrize("path", PYTHON_DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_python_blocks_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib

    matplotlib.use("Agg")  # a snippet's pyplot draws off screen
    import matplotlib.pyplot as plt
    monkeypatch.chdir(tmp_path)
    module = types.ModuleType("ddxval_docs_snippets")  # a module, as a notebook's __main__ is:
    monkeypatch.setitem(sys.modules, module.__name__, module)  # dataclasses look it up
    before = set(registered())
    try:
        for block in (b for b in _blocks("python") if b.path == path):
            code = compile(block.text, str(block), "exec")
            with contextlib.redirect_stdout(io.StringIO()):
                exec(code, module.__dict__)  # the documents' own snippets
    finally:
        for name in set(registered()) - before:  # a snippet that registers a simulator
            unregister(name)
        plt.close("all")


# --- what the documents say -------------------------------------------------------------------


def test_readme_is_a_front_page() -> None:
    assert len(README.read_text(encoding="utf-8").splitlines()) <= 250


def test_linked_files_exist_and_pictures_are_small() -> None:
    for path in DOCUMENTS:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text("utf-8")):
            if "://" in target:
                continue
            linked = (path.parent / target).resolve()
            assert linked.exists(), f"{path.relative_to(ROOT)} links to a missing {target}"
            if linked.suffix == ".png":
                assert linked.stat().st_size < 400_000, f"{target}: keep pictures small"


WORK_WORDS = re.compile(
    r"\b(this|the|another|last|previous|next) session('s)?\b|\bhelper's\b|\bhelpers'|"
    r"\bissues? [0-9]+", re.IGNORECASE,
)  # fmt: skip


def test_documents_speak_of_the_software_not_of_its_making() -> None:
    for path in DOCUMENTS:
        for number, line in enumerate(path.read_text("utf-8").splitlines(), start=1):
            assert not WORK_WORDS.search(line), f"{path.relative_to(ROOT)}:{number}: {line}"


def test_environment_variables_are_those_ddxval_reads() -> None:
    from ddxval.compare import simulators
    from ddxval.simulator import THREADS_VARIABLE

    read = {simulators.SIMULATORS_VARIABLE, simulators.NO_AUTOLOAD_VARIABLE, THREADS_VARIABLE}
    assert read == ENVIRONMENT
    assert os.environ.get(simulators.NO_AUTOLOAD_VARIABLE) == "1"  # the docs run built-ins only
