"""The README's Python example runs as it is shown (paths under
../shared/data pointed at the real logs, in a scratch folder)."""

import os
import re

import pytest

from conftest import DATA, ROOT


def test_readme_python_example_runs(tmp_path, capsys):
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Python"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    if not (DATA / "ardupilot_sitl_gps_spoof" / "00000235.BIN").exists():
        pytest.skip("real logs absent (../shared/data not here)")
    code = code.replace("../shared/data", str(DATA))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert (tmp_path / "ekf3.yaml").exists()
    printed = capsys.readouterr().out
    fraction = float(re.search(r"([0-9.]+)% of", printed).group(1))
    assert fraction > 1.0  # the spoofed flight is flagged
    try:
        import matplotlib  # noqa: F401
        assert (tmp_path / "score.png").stat().st_size > 1000
    except ImportError:
        pass
