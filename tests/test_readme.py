import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_exactly_the_readme_test_command():
    blocks = re.findall(r"```bash\n(.*?)\n```", (ROOT / "README.md").read_text(), re.S)
    test_cmds = [b for b in blocks if "pytest" in b]
    assert len(test_cmds) == 1
    ci_lines = [ln for ln in (ROOT / ".ci/run").read_text().splitlines()
                if ln and not ln.startswith(("#", "set ", "cd "))]
    assert ci_lines == [test_cmds[0]]
    assert "torch==2.13.0" in test_cmds[0]
