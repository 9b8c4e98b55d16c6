"""Every command the README and the book show runs here, or is proven to be one CI runs.

The commands are extracted from README.md and docs/*.md: every line of a ```sh (bash, shell,
console) block, every line of another non-Python block that starts with a program, and every
inline code span whose first word is a program (`autotuner`, `scripts/run`, `cargo`, ...) or an
autotuner subcommand followed by flags (`tune --out DIR`). Each goes to the rule of its program;
a command no rule knows fails the test, so nothing shown is skipped.

- **autotuner** (also `target/release/autotuner`, `cargo run --release -p autotuner --` and the
  bare subcommands): the placeholders become values (`P` a profile, `..` a gain, `DIR`, `F`, `G`,
  `H`, `FILE` files in a temporary directory; `--params FILE` a PX4 parameter file), `a|b` runs each alternative, `[...]` is included,
  `<command>` is every subcommand. Then (1) clap parses the shown arguments: with `--help`
  appended the binary exits 0 only if every argument before it parses (clap reads them in order
  and stops at `--help`; an unknown flag or a bad value is an error), and (2) the command runs, in
  a temporary directory, its output flags pointed there, with the cheaper settings of `SHORTER`
  appended for the flags it does not show (fewer starts, iterations, seeds, scenarios, one
  profile): the shown flags as shown, only the budget smaller. `bench` is only parsed: whatever
  its `--seconds`, it tunes four profiles and times a tuning on 1 and all threads (minutes),
  and what it measures is the loop the other tests run. `methods` is only parsed too: it runs
  twelve optimiser settings on five profiles (minutes); the reference grids it reads are checked against
  their scenarios and the default search by autotuner/tests/tune_vs_grid.rs.
- **scripts/run main ARGS**: the script runs `autotuner tune --robust` with the five profiles and
  `--h-end 0` unless ARGS name them; the test reads that line from scripts/run and runs the same
  arguments through the autotuner rule.
- **scripts/run test, .ci/run, cargo, git, pytest**: what CI runs. A command whose words are all
  in one command of `.ci/run` or of scripts/run's `test` branch (`cargo test --workspace` in
  `cargo test --workspace --release -q`) is that invocation. Other cargo commands are checked
  against `cargo metadata`: each `-p` is a workspace package, each `--test`/`--bench` one of its
  targets, a filter after `--` names a function of that target, an environment variable set in
  front is read by the workspace's sources; pytest commands collect (`--collect-only`) the files
  they name, which CI's `pytest tests` runs.
- **Python scripts** (`tests/*.py`): their own argparse parser parses the shown arguments and the
  script stops there (what each does is tested elsewhere: tests/test_fmpy_loop.py flies
  fmpy_loop's loop, tests/test_docs.py checks what fmu_reference.py writes).
- **scripts/mutants, scripts/valgrind** (hours and minutes, not in CI): `bash -n` parses the
  script and its usage line states the synopsis the book shows.
- **pythonfmu, fmpy**: run (the plant of the guide is built and tuned, `fmpy validate` validates
  a bundled FMU); `pythonfmu build` alone is the start of the guide's command.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from functools import lru_cache

import pytest
from conftest import REPO, autotuner_bin, fmu_dir

PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
AUTOTUNER = ("autotuner", "target/release/autotuner")
PROGRAMS = (*AUTOTUNER, "scripts/run", "scripts/mutants", "scripts/valgrind", ".ci/run", "cargo", "git", "pytest",
            "python3", ".venv/bin/python", "pythonfmu", "fmpy", "python", "pip")
# The venv scripts/run test installs the Python package's wheel into (before these tests run).
WHEEL_VENV = REPO / "target" / "wheel-venv"
SHELL_BLOCKS = ("sh", "bash", "shell", "console")

# The cheaper budget a shown autotuner command runs with: each flag is appended when the command
# does not show it (the shown ones run as shown).
SHORTER = {
    "tune": {"--profile": "minimum_energy", "--starts": "1", "--max-iters": "3", "--noise-seeds": "1",
             "--heatmap-grid": "0", "--scenarios": "2", "--quiet": None},
    "schedule": {"--profile": "minimum_energy", "--altitudes": "1,2", "--starts": "1", "--max-iters": "3",
                 "--noise-seeds": "1", "--scenarios": "2", "--quiet": None},
    "evaluate": {"--profile": "minimum_energy", "--noise-seeds": "1", "--scenarios": "2"},
}
# Parsed, not run (see the module doc).
PARSED_ONLY = {"bench", "methods"}


def subcommands(cli) -> list[str]:
    text = subprocess.run([str(cli), "--help"], capture_output=True, text=True, check=True).stdout
    block = text.split("Commands:\n", 1)[1].split("\n\n", 1)[0]
    return [line.split()[0] for line in block.splitlines() if line.strip() and line.split()[0] != "help"]


def shown_commands(subs) -> list[tuple[str, str]]:
    """(page, command) for every command of the README and the book."""
    out = []
    starts = PROGRAMS + tuple(subs)
    for page in PAGES:
        text = page.read_text()
        name = str(page.relative_to(REPO))
        for lang, body in re.findall(r"```(\w*)\n(.*?)```", text, flags=re.S):
            if lang == "python":
                continue
            for line in re.sub(r"\\\n\s*", " ", body).splitlines():
                line = re.sub(r"\s+#.*$", "", line).strip()
                if lang in SHELL_BLOCKS and line or re.sub(r"^(\w+=\S+\s+)+", "", line).split(" ")[0] in PROGRAMS:
                    out.append((name, line))
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        for span in re.findall(r"`([^`]+)`", prose):
            if "\n\n" in span:
                continue
            span = " ".join(span.split())
            words = re.sub(r"^([A-Z_]+=\S+\s+)+", "", span).split()
            if not words or words[0] not in starts or (len(words) == 1 and span != ".ci/run"):
                continue  # not a command, or a program's name in a sentence
            if words[0] in subs and (len(words) < 2 or not words[1].startswith(("-", "["))):
                continue  # a subcommand's name in a sentence, not a command
            if words[0] == "autotuner" and len(words) > 1 and words[1] not in subs and words[1] != "<command>":
                continue
            out.append((name, span))
    return out


# --------------------------------------------------------------------------------------------
# autotuner
# --------------------------------------------------------------------------------------------


def expand(args: list[str], subs) -> list[list[str]]:
    """The shown arguments as runnable variants: `[x]` included, `x...` once, `a|b` each, `<command>`
    every subcommand, `--svg/--png` both flags."""
    variants = [[]]
    for a in args:
        a = a.removesuffix("...").strip("[]")
        if a == "<command>":
            variants = [v + [s] for v in variants for s in subs]
        elif re.fullmatch(r"--[a-z-]+(/--[a-z-]+)+", a):
            variants = [v + [f] for v in variants for f in [" ".join(a.split("/"))]]
            variants = [v[:-1] + v[-1].split() for v in variants]
        elif "|" in a:
            variants = [v + [alt] for v in variants for alt in a.split("|")]
        elif a:
            variants = [v + [a] for v in variants]
    return variants


def values(args: list[str], tmp, sub: str) -> list[str]:
    """Placeholders and output paths replaced by values in `tmp`."""
    thrust = tmp / "thrust.txt"
    thrust.write_text("0.3\n" * 40)
    states = tmp / "states.txt"
    states.write_text("2.0,0.0,0.0\n" * 40)
    params = tmp / "f.params"
    params.write_text("1\t1\tMPC_Z_P\t1.5\t9\n1\t1\tMPC_Z_VEL_P_ACC\t12\t9\n1\t1\tMPC_USE_HTE\t0\t6\n")
    given = {"--kp": "2", "--land-speed": "0.15", "--kd": "0.5", "--profile": "minimum_energy", "--h-start": "2", "--heatmap-grid": "2",
             "--thrust-table": str(thrust), "--states": str(states), "--params": str(params),
             "--plant-fmu": str(fmu_dir() / "2.0" / "QuadrotorPlant.fmu")}
    outputs = {"--out": str(tmp / ("F.ssp" if sub == "ssp" else "out")), "--csv": str(tmp / "f.csv"),
               "--svg": str(tmp / "g.svg"), "--png": str(tmp / "h.png")}
    out = []
    for i, a in enumerate(args):
        prev = args[i - 1] if i else ""
        placeholder = re.fullmatch(r"[A-Z][A-Z0-9_]*(\.ssp)?|\.\.", a)
        if prev in outputs and not a.startswith("-"):
            a = outputs[prev]
        elif placeholder:
            assert prev in given, f"no value for the placeholder {a} after {prev!r}"
            a = given[prev]
        if prev in outputs and a.startswith("-"):
            out.append(outputs[prev])  # `--out` shown without its value
        out.append(a)
    if out and out[-1] in outputs:
        out.append(outputs[out[-1]])
    return out


def shorter(args: list[str]) -> list[str]:
    sub = args[0]
    extra = []
    for flag, value in SHORTER.get(sub, {}).items():
        if flag in args or (flag == "--scenarios" and "--robust" not in args and "--validate" not in args):
            continue
        extra += [flag] if value is None else [flag, value]
    return args + extra


def check_autotuner(cli, args, subs, tmp, budget):
    assert args and args[0] in [*subs, "--help", "<command>"], f"not an autotuner subcommand: {args}"
    for variant in expand(args, subs):
        run = values(variant, tmp, variant[0])
        p = subprocess.run([str(cli), *run, "--help"], capture_output=True, text=True, cwd=tmp, timeout=60)
        assert p.returncode == 0, f"clap refuses the shown arguments {run}:\n{p.stderr}"
        if variant[0] in PARSED_ONLY or "--help" in variant:
            continue
        t0 = time.perf_counter()
        p = subprocess.run([str(cli), *shorter(run)], capture_output=True, text=True, cwd=tmp, timeout=600)
        budget.append((" ".join(variant), time.perf_counter() - t0))
        assert p.returncode == 0, f"{' '.join(shorter(run))} failed ({p.returncode}):\n{p.stderr[-3000:]}"


def autotuner_args(words: list[str]) -> list[str] | None:
    """The autotuner arguments of a command that runs the autotuner, else None."""
    if words[0] in AUTOTUNER:
        return words[1:]
    run = ["cargo", "run", "--release", "-p", "autotuner", "--"]
    if words[: len(run)] == run:
        return words[len(run):]
    return None


def run_main_args(args: list[str]) -> list[str]:
    """What `scripts/run main ARGS` passes to `autotuner tune` (read from scripts/run)."""
    script = (REPO / "scripts" / "run").read_text()
    main = script.split("  main)\n", 1)[1].split("\n    ;;", 1)[0]
    line = 'cargo run --release -q -p autotuner -- tune --robust "${profiles[@]}" "${ground[@]}" "$@"'
    assert line in main, "scripts/run main no longer runs the line this test reads"
    profiles = re.search(r"profiles=\((.*?)\)", main, flags=re.S).group(1).split()
    ground = re.search(r"ground=\((.*?)\)", main).group(1).split()
    if "--profile" in args:
        profiles = []
    if any(a == "--h-end" or a.startswith("--h-end=") for a in args):
        ground = []
    return ["tune", "--robust", *profiles, *ground, *args]


# --------------------------------------------------------------------------------------------
# What CI runs, cargo, scripts
# --------------------------------------------------------------------------------------------


def ci_commands() -> list[list[str]]:
    """The commands of .ci/run and of scripts/run's `test` branch, as words."""
    ci = (REPO / ".ci" / "run").read_text()
    test = (REPO / "scripts" / "run").read_text().split("  test)\n", 1)[1].split("\n    ;;", 1)[0]
    lines = [re.sub(r'^(if ! )?(\w+=("[^"]*"|\S+)\s+)*', "", line.strip()).removesuffix("; then")
             for line in (ci + "\n" + test).splitlines()]
    return [line.replace(".venv/bin/python -m pytest", "pytest").split() for line in lines
            if line and not line.startswith("#")]


def run_by_ci(words: list[str]) -> bool:
    """Whether CI runs `words`: one of its commands has the same program and subcommand and every
    word of `words`."""
    def head(w):  # the program and its first word that is not a flag
        return w[:1] + [x for x in w[1:] if not x.startswith("-")][:1]

    return any(head(c) == head(words) and set(words) <= set(c) for c in ci_commands())


@lru_cache(maxsize=None)
def workspace():
    p = subprocess.run(["cargo", "metadata", "--no-deps", "--format-version", "1", "--offline"], cwd=REPO,
                       capture_output=True, text=True, check=True)
    import json

    return {pkg["name"]: pkg for pkg in json.loads(p.stdout)["packages"]}


def check_cargo(words: list[str], env: list[str]):
    sub = words[1]
    assert sub in ("test", "bench", "doc", "run", "build"), f"cargo {sub}"
    cargo_args, _, test_args = " ".join(words[2:]).partition(" -- ")
    cargo_args = cargo_args.split()
    pkgs = workspace()
    names, targets, i = [], [], 0
    while i < len(cargo_args):
        a = cargo_args[i]
        if a in ("-p", "--package", "--test", "--bench", "--features"):
            value = cargo_args[i + 1]
            i += 2
            if a in ("-p", "--package"):
                assert value in pkgs, f"-p {value}: no such workspace package"
                names.append(value)
            elif a == "--features":
                assert all(value in pkgs[n]["features"] for n in names), f"--features {value}"
            else:
                kind = a[2:]
                found = [t for n in names for t in pkgs[n]["targets"] if kind in t["kind"] and t["name"] == value]
                assert found, f"{a} {value}: no such target in {names}"
                targets += found
            continue
        assert a in ("--release", "--workspace", "--no-deps", "-q", "--quiet", "--all-targets"), f"cargo flag {a}"
        i += 1
    sources = "".join(open(t["src_path"]).read() for t in targets)
    for a in test_args.split():
        if a.startswith("-"):
            assert a in ("--nocapture", "--ignored", "--include-ignored", "--exact"), f"libtest flag {a}"
        else:
            assert re.search(rf"\b{re.escape(a)}\b", sources), f"no test or bench named {a} in {targets}"
    for var in env:
        name = var.split("=", 1)[0]
        hits = subprocess.run(["grep", "-rlq", "--include=*.rs", name, "."], cwd=REPO)
        assert hits.returncode == 0, f"{name}: no source reads it"


def check_script_usage(words: list[str]):
    """`bash -n` parses the script, and its header's usage line is the synopsis shown (optional
    arguments shown with or without their brackets)."""
    script = REPO / words[0]
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0, f"{script} does not parse"
    usages = re.findall(r"^#\s+(scripts/\S+.*)$", script.read_text(), flags=re.M)
    plain = lambda u: re.sub(r"[\[\]]", "", u).split()  # noqa: E731
    assert any(plain(u) == plain(" ".join(words)) for u in usages), f"{script}'s usage is {usages}"


def check_python_script(words: list[str], tmp, python: str = sys.executable):
    """The script's own argparse parser parses the shown arguments (run by `python`); the script
    stops there."""
    path = REPO / words[1]
    code = ("import argparse, runpy, sys\n"
            "parse = argparse.ArgumentParser.parse_args\n"
            "def parse_only(self, *a, **k):\n"
            "    parse(self, *a, **k)\n"
            "    raise SystemExit(0)\n"
            "argparse.ArgumentParser.parse_args = parse_only\n"
            f"sys.argv = {[str(path), *words[2:]]!r}\n"
            f"sys.path.insert(0, {str(path.parent)!r})\n"
            f"runpy.run_path({str(path)!r}, run_name='__main__')\n")
    p = subprocess.run([python, "-c", code], capture_output=True, text=True, cwd=tmp, timeout=120)
    assert p.returncode == 0, f"{' '.join(words)}: the script's parser refuses it:\n{p.stderr}"


def wheel_python() -> str:
    python = WHEEL_VENV / "bin" / "python"
    assert python.is_file(), f"{python}: scripts/run test builds the wheel and this venv before these tests"
    return str(python)


def check_pip_install(words: list[str]):
    """`pip install WHEEL [packages]`: the wheel the glob names was built, and pip would install it
    into the wheel's venv (a dry run, offline)."""
    wheels = sorted(REPO.glob(words[2]))
    assert len(wheels) == 1, f"{words[2]}: {len(wheels)} wheels built (scripts/run wheel builds one)"
    p = subprocess.run([wheel_python(), "-m", "pip", "install", "--dry-run", "--no-deps", "--no-index",
                        "--force-reinstall", str(wheels[0])], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"{' '.join(words)}:\n{p.stdout}{p.stderr}"


def venv_env() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{os.path.dirname(sys.executable)}:{env['PATH']}"
    return env


def check_shell(line: str, cli, tmp):
    """A shell line (the guide's pythonfmu plant) run as shown, /tmp paths in `tmp`, the autotuner
    binary the one under test, with the budget of `SHORTER`."""
    line = line.replace("/tmp/", f"{tmp}/").replace("target/release/autotuner", str(cli))
    m = re.search(rf"{re.escape(str(cli))} (tune .*)$", line)
    if m:
        line = line[: m.start(1)] + shlex.join(shorter(shlex.split(m.group(1))))
    p = subprocess.run(["bash", "-c", line], capture_output=True, text=True, cwd=REPO, env=venv_env(), timeout=600)
    assert p.returncode == 0, f"{line}:\n{p.stderr[-3000:]}"


# --------------------------------------------------------------------------------------------
# The test
# --------------------------------------------------------------------------------------------


def check(page: str, command: str, cli, subs, tmp, shown: list[str], budget, shell_tmp):
    env = re.match(r"^((?:[A-Z_]+=\S+\s+)*)", command).group(1).split()
    words = command[len(" ".join(env)):].split() if env else command.split()
    args = autotuner_args(words)
    if command.startswith("LD_PRELOAD=") or "$(" in command or words[0] == "pythonfmu" and len(words) > 2:
        check_shell(command, cli, shell_tmp)
    elif args == ["..."]:
        check_cargo(words[:-2], env)  # `cargo run --release -p autotuner -- ...`: any of the commands
    elif args is not None:
        check_autotuner(cli, args, subs, tmp, budget)
    elif words[0] in subs:
        check_autotuner(cli, words, subs, tmp, budget)
    elif words[:2] == ["scripts/run", "main"]:
        check_autotuner(cli, run_main_args(words[2:]), subs, tmp, budget)
    elif words == [".ci/run"]:
        assert os.access(REPO / ".ci" / "run", os.X_OK) and ["scripts/run", "test"] in ci_commands()
    elif words[0] in ("scripts/mutants", "scripts/valgrind"):
        check_script_usage(words)
    elif words[0] == "pytest":
        assert run_by_ci(["pytest", "tests"]), "CI no longer runs pytest over tests/"
        p = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", *words[1:]], cwd=REPO,
                           capture_output=True, text=True, env=venv_env(), timeout=120)
        assert p.returncode == 0, f"{command}: {p.stdout[-2000:]}{p.stderr[-2000:]}"
    elif words[0] in ("python3", ".venv/bin/python") and words[1].startswith("tests/"):
        check_python_script(words, tmp)
    elif words[0] == "python" and words[1].startswith(("examples/", "python/benches/")):
        check_python_script(words, tmp, wheel_python())
    elif words[:2] == ["pip", "install"] and len(words) > 2 and words[2].startswith("target/wheels/"):
        check_pip_install(words)
    elif words == ["scripts/run", "wheel"]:
        script = (REPO / "scripts" / "run").read_text()
        assert "\n  wheel)\n" in script and any(c == ["wheel"] for c in ci_commands()), "CI no longer builds the wheel"
    elif words[0] == "pythonfmu":
        assert any(s.split()[: len(words)] == words and s != command for s in shown), command
    elif words[:2] == ["fmpy", "validate"]:
        fmu = fmu_dir() / "2.0" / "QuadrotorPlant.fmu"
        p = subprocess.run(["fmpy", *words[1:], str(fmu)], capture_output=True, text=True, env=venv_env(), timeout=120)
        assert p.returncode == 0, f"fmpy validate {fmu}:\n{p.stdout}{p.stderr}"
    elif run_by_ci(words):
        pass  # CI runs this very invocation (run_by_ci read it from .ci/run or scripts/run)
    elif words[0] == "cargo":
        check_cargo(words, env)
    else:
        pytest.fail(f"{page}: no rule checks the command `{command}`", pytrace=False)


def test_every_command_of_the_readme_and_the_book_runs(cli, tmp_path):
    subs = subcommands(cli)
    shown = [c for _, c in shown_commands(subs)]
    budget = []
    failures = []
    shell_tmp = tmp_path / "shell"
    shell_tmp.mkdir()
    pages = {}
    for page, command in shown_commands(subs):
        pages.setdefault(command, []).append(page)
    for i, (command, where) in enumerate(pages.items()):
        page = ", ".join(sorted(set(where)))
        tmp = tmp_path / str(i)
        tmp.mkdir()
        try:
            check(page, command, cli, subs, tmp, shown, budget, shell_tmp)
        except AssertionError as e:
            failures.append(f"{page}: `{command}`: {e}")
    slowest = sorted(budget, key=lambda b: -b[1])[:5]
    print("slowest:", ", ".join(f"{c} {s:.1f} s" for c, s in slowest))
    assert not failures, "\n\n".join(failures)
    assert len(shown) > 50


def test_the_extractor_finds_commands_in_blocks_spans_and_tables(cli):
    subs = subcommands(cli)
    shown = shown_commands(subs)
    commands = {c for _, c in shown}
    assert "scripts/run main" in commands and "scripts/run test" in commands  # the README's sh block
    assert ".venv/bin/python tests/fmpy_loop.py --runs 20" in commands  # a span in a table
    assert "tune --out DIR" in commands  # a bare subcommand with flags
    assert not any(c.startswith("autotuner_schedule_lookup") for c in commands)  # a C function


def test_a_wrong_flag_fails(cli, tmp_path):
    subs = subcommands(cli)
    with pytest.raises(AssertionError, match="clap refuses"):
        check_autotuner(cli, ["simulate", "--no-such-flag"], subs, tmp_path, [])
    with pytest.raises(AssertionError, match="clap refuses"):
        check_autotuner(cli, ["bench", "--seconds", "three"], subs, tmp_path, [])
    with pytest.raises(AssertionError, match="failed"):
        check_autotuner(cli, ["simulate", "--profile", "energy_optimal"], subs, tmp_path, [])  # no Table 2 gains
    with pytest.raises(AssertionError, match="no such target"):
        check_cargo(["cargo", "test", "-p", "landing", "--test", "no_such_test"], [])
    with pytest.raises(AssertionError, match="refuses"):
        check_python_script([".venv/bin/python", "tests/fmpy_loop.py", "--laps", "20"], tmp_path)
    with pytest.raises(AssertionError, match="usage"):
        check_script_usage(["scripts/valgrind", "--calls", "9"])
    assert not run_by_ci(["cargo", "test", "--workspace", "--frozen"])
    assert run_by_ci(["cargo", "test", "--workspace", "--release"])
