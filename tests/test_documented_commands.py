"""Every ``python -m dylam_np.train ...`` and ``python -m dylam_np.sweep ...`` quoted in
README.md and docs/*.md runs with ``--dry-run`` and is valid (issue 18, item 3), so no
documented command can rot.

Commands are taken from fenced code blocks (a line ending in a backslash goes on on the
next; ``&&`` and ``;`` separate commands; ``#`` starts a comment) and from inline code (a
span may run over a line break). A mention of the program with no arguments names it and is
not a command; ``--help`` runs as it is (exit 0, the usage printed). Each option must be
named in full (argparse would take ``--total-step`` for ``--total-steps``; a document
should not). Each command runs in a fresh empty directory, so relative run directories are
new, and must leave it, and the tiny run it may resume, exactly as they were.

Placeholders, and what the test puts in their place (``SUBSTITUTES``; a command with a
placeholder not listed here fails, so a new one must be added with its reason). Paths such
as ``runs/NAME`` and ``DIR/<experiment>__<seed>`` are used as written: new directories in
the empty working directory.

=============================  ==============================================================
``DIR``, ``RUN_DIR``,          ``--resume``'s run: a tiny finished run of the tests' toy
``SOME_RUN``                   environment, made once for this module
``S``                          a seed: 1
``N``                          a step budget: 1000
``PRESET``                     a preset: ``soccer``
``HEAD_IP:6379``               ``127.0.0.1:PORT`` of a socket this test listens on: a dry run
                               only probes that something answers at the address
``my_package:MyEnv-v0``        a user's vector-reward environment: ``tests.toy_envs:ToyVec-v0``
                               (two components, as the command's two ranges)
``--weighting ...``            the sweep's template of its runs' command: ``--weighting dylam``
``sweep ...``                  any sweep: ``soccer-grid``
``...`` (last)                 "and the options listed beside it": left out
=============================  ==============================================================

Skipped, with the reason pytest prints (``NEEDS``): a command of MO-Gymnasium's environments
without ``mo_gymnasium`` installed, and one of ``--backend ray`` without Ray (CI installs
both, requirements-mo.txt and requirements-ray.txt, so there they run).
"""
import hashlib
import os
import re
import shlex
import socket

import pytest

import tests.toy_envs  # noqa: F401  (registers ToyVec-v0)
from dylam_np.runs import options, run_config as cli
from dylam_np.experiments import sweep
from dylam_np.runs import train as train_cli

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = ["README.md"] + sorted(os.path.join("docs", n)
                              for n in os.listdir(os.path.join(ROOT, "docs")) if n.endswith(".md"))
PROGRAMS = {"dylam_np.train": train_cli.main, "dylam_np.sweep": sweep.main}
PARSERS = {"dylam_np.train": options.train_parser, "dylam_np.sweep": sweep.build_parser}
#: A program's name followed by ":" is its output (``python -m dylam_np.train: error: ...``).
COMMAND = re.compile(r"python -m (dylam_np\.(?:train|sweep))(?![\w.:])(.*)")

RUN = "{run}"
SUBSTITUTES = {"DIR": RUN, "RUN_DIR": RUN, "SOME_RUN": RUN, "S": "1", "N": "1000", "PRESET": "soccer",
               "HEAD_IP:6379": "127.0.0.1:{port}",
               "my_package:MyEnv-v0": "tests.toy_envs:ToyVec-v0"}
#: A command naming one of these needs the module (the reason is what pytest reports).
NEEDS = {"mo_gymnasium:": ("mo_gymnasium", "MO-Gymnasium is not installed "
                                           "(pip install -r requirements-mo.txt)"),
         "--backend ray": ("ray", "Ray is not installed (pip install -r requirements-ray.txt)")}


def extract(text):
    """``(line, program, argument text)`` of every command quoted in a Markdown text."""
    found = []
    fence = re.compile(r"^ *```[^\n]*\n(.*?)^ *```", re.S | re.M)

    def take(command, line):
        m = COMMAND.match(command)
        if m:
            found.append((line, m.group(1), m.group(2).strip()))

    for block in fence.finditer(text):
        first = text.count("\n", 0, block.start(1)) + 1
        lines = block.group(1).split("\n")
        n = 0
        while n < len(lines):
            start, line = n, lines[n]
            while line.rstrip().endswith("\\") and n + 1 < len(lines):  # a continuation
                n += 1
                line = line.rstrip()[:-1] + " " + lines[n]
            n += 1
            for part in re.split(r"&&|;", line.split(" #")[0]):
                take(" ".join(part.split()), first + start)
    rest = fence.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)  # keeps line numbers
    for span in re.finditer(r"`([^`]+)`", rest):
        command = " ".join(span.group(1).split())
        if command.startswith("python -m "):
            take(command, rest.count("\n", 0, span.start()) + 1)
    return found


def documented():
    """Every documented command: ``(where, program, argument text)``."""
    found = []
    for doc in DOCS:
        with open(os.path.join(ROOT, doc)) as f:
            text = f.read()
        found += [(f"{doc}:{line}", program, args) for line, program, args in extract(text)]
    return found


COMMANDS = [c for c in documented() if c[2]]
PROGRAM_NAMES = [c for c in documented() if not c[2]]  # "python -m dylam_np.train" alone


def argv_of(args, run, port):
    """The command's arguments with its placeholders replaced (``SUBSTITUTES``)."""
    words = shlex.split(args)
    if words and words[-1] == "...":  # "and the options beside it"
        words = words[:-1]
    words = [{"--weighting": "dylam", None: "soccer-grid"}.get(words[i - 1] if i else None, w)
             if w == "..." else w for i, w in enumerate(words)]
    return [SUBSTITUTES.get(w, w).format(run=run, port=port) for w in words] + ["--dry-run"]


def tree(path):
    found = {}
    for top, dirs, files in os.walk(path):
        for name in files:
            with open(os.path.join(top, name), "rb") as f:
                found[os.path.relpath(os.path.join(top, name), path)] = \
                    hashlib.sha256(f.read()).hexdigest()
        found.update({os.path.relpath(os.path.join(top, d), path): "dir" for d in dirs})
    return found


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("documented") / "toy")
    assert train_cli.main(["--env", "tests.toy_envs:ToyVec-v0", "--total-steps", "600",
                           "--quiet", "--out", out]) == 0
    return out


@pytest.fixture()
def listening_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def dry_run(program, args, run, port, capsys):
    try:
        code = PROGRAMS[program](argv_of(args, run, port))
    except SystemExit as e:  # --help: argparse prints it and exits
        code = e.code
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def test_the_commands_are_found():
    """The extraction itself: blocks, continuations, inline spans over a line break."""
    text = ("Run `python -m dylam_np.train\nlunar --seed 2` or:\n\n```bash\n"
            "pip install x && python -m dylam_np.train soccer   # a comment\n"
            "python -m dylam_np.sweep soccer-grid --seeds 3 \\\n    --backend ray\n"
            "python benchmarks/ppo_lunar.py\n```\nand `python -m dylam_np.sweep`.\n")
    assert extract(text) == [(5, "dylam_np.train", "soccer"),
                             (6, "dylam_np.sweep", "soccer-grid --seeds 3 --backend ray"),
                             (1, "dylam_np.train", "lunar --seed 2"),
                             (10, "dylam_np.sweep", "")]
    assert len(COMMANDS) >= 35 and {p for _, p, _ in COMMANDS} == set(PROGRAMS)
    heads = [args for _, _, args in COMMANDS if "HEAD_IP" in args]
    assert heads == ["soccer-grid --preset soccer-table2 --seeds 3 --sync-every 3600 "
                     "--backend ray --address HEAD_IP:6379"]


@pytest.mark.parametrize("where, program, args", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_every_documented_command_is_valid(where, program, args, tiny_run, listening_port,
                                           tmp_path, capsys, monkeypatch):
    for marker, (module, reason) in NEEDS.items():
        if marker in args:
            pytest.importorskip(module, reason=reason)
    options = {o for a in PARSERS[program]()._actions for o in a.option_strings}
    for word in shlex.split(args):  # whole names: argparse would take "--total-step" too
        assert not word.startswith("--") or word.split("=")[0] in options, \
            f"{where}: {word.split('=')[0]} is not an option of python -m {program}"
    monkeypatch.chdir(tmp_path)
    before = tree(tiny_run)
    code, said = dry_run(program, args, tiny_run, listening_port, capsys)
    assert code == 0, f"{where}: python -m {program} {args}\n{said}"
    assert ("usage:" if "--help" in args.split() else "dry run") in said
    assert os.listdir(tmp_path) == [], f"{where} wrote {os.listdir(tmp_path)}"
    assert tree(tiny_run) == before


def test_a_broken_documented_command_fails(tiny_run, listening_port, tmp_path, capsys,
                                           monkeypatch):
    """The check can fail: docs/commands.md with one option's name changed, and with a
    preset that does not exist, gives commands whose dry run is refused."""
    monkeypatch.chdir(tmp_path)
    with open(os.path.join(ROOT, "docs", "commands.md")) as f:
        readme = f.read()
    for old, new in (("--queue-len 1", "--queue-length 1"), ("train soccer-table2 ",
                                                              "train soccer-table3 ")):
        assert old in readme
        marker = new.split()[-2 if new.endswith("1") else -1]
        broken = [c for c in extract(readme.replace(old, new)) if marker in c[2]]
        assert len(broken) == 1, broken
        for _, program, args in broken:
            code, said = dry_run(program, args, tiny_run, listening_port, capsys)
            assert code == 2 and "error:" in said, said
