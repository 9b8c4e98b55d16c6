"""`pip install <wheel>` into a venv that has nothing else, and the README's Python example
there: the wheel brings all it needs but numpy, which pip fetches."""

from __future__ import annotations

import re
import subprocess
import venv

from conftest import REPO


def test_the_wheel_alone_runs_the_readmes_example(tmp_path):
    wheels = sorted((REPO / "target" / "wheels").glob("landing_autotuner-*.whl"))
    assert len(wheels) == 1, f"{len(wheels)} wheels in target/wheels: scripts/run wheel builds one"
    venv.create(tmp_path / "venv", with_pip=True)
    python = tmp_path / "venv" / "bin" / "python"
    p = subprocess.run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", str(wheels[0])],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    listed = subprocess.run([str(python), "-m", "pip", "list", "--format=freeze"], capture_output=True, text=True,
                            check=True).stdout
    installed = {line.split("==")[0].lower().replace("-", "_") for line in listed.split()}
    assert installed - {"pip", "setuptools", "wheel"} == {"landing_autotuner", "numpy"}, listed
    readme = (REPO / "README.md").read_text()
    block = next(b for b in re.findall(r"```python\n(.*?)```", readme, flags=re.S) if "landing_autotuner" in b)
    p = subprocess.run([str(python), "-c", block], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "QuadrotorPlant.fmu" in p.stdout
