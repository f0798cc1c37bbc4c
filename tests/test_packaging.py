"""A built wheel installs the aff namespace alone, and works outside the checkout."""

import re
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def readme_script():
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)[0]


@pytest.mark.slow
def test_a_wheel_installs_aff_and_runs_the_readme_example_in_a_fresh_environment(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                    str(tmp_path / "dist"), str(ROOT)], check=True, capture_output=True)
    wheel, = (tmp_path / "dist").glob("aff-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names} - {"aff"}
    assert len(tops) == 1 and tops.pop().endswith(".dist-info")      # no models/, design/, ...
    for data in ("aff/models/sensors/suites/ads.toml", "aff/design/designs/ads-aff.toml",
                 "aff/design/sensing/placements/ads-hull.toml",
                 "aff/design/export/templates/c/controller.h.in"):
        assert data in names
    venv = tmp_path / "venv"           # without its own pip (seconds): this pip installs into it
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; "
                                "print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    # the dependencies come from this environment, as a plain path entry: the .pth files
    # there (among them this checkout's editable install) are not processed
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
                    "--no-deps", "--no-index", str(wheel)], check=True, capture_output=True)
    run = {"cwd": tmp_path, "capture_output": True, "text": True, "timeout": 600}
    found = subprocess.run([str(python), "-c", "import importlib.util as u, aff.models as m; "
                            "print([u.find_spec(n) for n in ('models', 'design', 'verify')]); "
                            "print(m.__file__)"], **run)
    assert found.returncode == 0, found.stderr
    specs, location = found.stdout.splitlines()
    assert specs == "[None, None, None]"
    assert Path(location).is_relative_to(site)
    helped = subprocess.run([str(venv / "bin" / "aff"), "--help"], **run)
    assert helped.returncode == 0 and "certify" in helped.stdout, helped.stderr
    script = tmp_path / "design_script.py"
    script.write_text(readme_script())
    result = subprocess.run([str(python), str(script)], **run)
    assert result.returncode == 0, result.stderr
    assert "decay rate" in result.stdout and "rank 12" in result.stdout
