"""The docs: the FMU reference in docs/ cannot disagree with the model descriptions; the FMI 2.0 and 3.0
descriptions declare the same variables; and every relative link of the README and the book
points at a file (and a heading) that exists; the Python snippets run."""

import re
import xml.etree.ElementTree as ET

import fmu_reference
from fmu_reference import MODELS, PAGE, REPO, description, render, variables


def test_the_page_is_what_the_model_descriptions_render():
    assert PAGE.read_text() == render(), "run `python3 tests/fmu_reference.py --write` and commit the page"


def test_every_variable_of_every_fmu_is_on_the_page():
    text = PAGE.read_text()
    for model in MODELS:
        section = text.split(f"## {model}\n", 1)[1].split("\n## ", 1)[0]
        for v in variables(description("3.0", model)):
            assert f"| `{v['name']}` | {v['causality']} |" in section, f"{model}.{v['name']}"


def test_fmi2_declares_the_same_variables_with_the_same_causality():
    for model in MODELS:
        three = {(v["name"], v["causality"]) for v in variables(description("3.0", model))}
        root = description("2.0", model)
        two = {(v.get("name"), v.get("causality", "local")) for v in root.iter("ScalarVariable")}
        assert two == three, f"{model}: only in 2.0 {two - three}, only in 3.0 {three - two}"


def anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    a = heading.strip().lower()
    a = re.sub(r"[^\w\- ]", "", a)
    return a.replace(" ", "-")


def test_every_relative_link_of_the_readme_and_the_book_resolves():
    pages = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    broken = []
    for page in pages:
        text = page.read_text()
        # Links outside code blocks and spans.
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        prose = re.sub(r"`[^`\n]*`", "", prose)
        for target in re.findall(r"\]\(([^)\s]+)\)", prose):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, frag = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists():
                broken.append(f"{page.relative_to(REPO)}: {target} (no such file)")
                continue
            if frag and dest.suffix == ".md":
                headings = [anchor(h) for h in re.findall(r"^#+ (.*)$", dest.read_text(), flags=re.M)]
                if frag not in headings:
                    broken.append(f"{page.relative_to(REPO)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)


def test_the_generator_reads_units_from_declared_types():
    plant = {v["name"]: v for v in variables(description("3.0", "QuadrotorPlant"))}
    assert plant["z"]["unit"] == "m" and plant["thrust_cmd"]["unit"] == "N"
    ref = {v["name"]: v for v in variables(description("3.0", "LandingReference"))}
    assert ("5", "energy_optimal") in ref["profile"]["items"]
    assert fmu_reference.cell("a|b") == "a\\|b"
    assert ET is not None


def test_the_python_snippets_of_the_readme_and_the_guide_run(tmp_path):
    """Every ```python block that simulates our FMUs runs as shown, on the bundle under test."""
    import os
    import subprocess
    import sys

    from conftest import fmu_dir

    ran = 0
    for page in (REPO / "README.md", REPO / "docs" / "guide.md"):
        for block in re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S):
            if "target/fmu/" not in block:
                continue
            code = block.replace("'target/fmu/", f"'{fmu_dir()}/")
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                               env=dict(os.environ), timeout=300)
            assert p.returncode == 0, f"{page.name}:\n{block}\n{p.stderr}"
            ran += 1
    assert ran >= 2


def test_the_python_package_snippets_run(tmp_path):
    """Every ```python block that imports landing_autotuner runs as shown, in the venv that
    scripts/run test installs the wheel into (before these tests)."""
    import subprocess

    python = REPO / "target" / "wheel-venv" / "bin" / "python"
    assert python.is_file(), f"{python}: scripts/run test builds the wheel and this venv first"
    ran = 0
    for page in (REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))):
        for block in re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S):
            if "import landing_autotuner" not in block:
                continue
            p = subprocess.run([str(python), "-c", block], capture_output=True, text=True, cwd=tmp_path, timeout=600)
            assert p.returncode == 0, f"{page.name}:\n{block}\n{p.stderr}"
            ran += 1
    assert ran >= 2
