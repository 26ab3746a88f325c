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


def test_every_set_in_the_user_docs_names_a_config_key():
    from arm_reach.config import load_config
    docs = ["README.md", "docs/DESIGN.md", "docs/ASSETS.md"]
    keys = {k for d in docs for k in re.findall(r"--set ([a-z_][a-z0-9_.]*)=",
                                                (ROOT / d).read_text())} - {"key.sub"}
    assert len(keys) >= 5  # the README alone names five
    config = load_config("paper")
    for key in sorted(keys):
        node = config
        for part in key.split("."):
            assert hasattr(node, part), f"--set {key}: {part!r} is not a config key"
            node = getattr(node, part)


def test_every_key_and_value_in_the_user_docs_is_a_setting_a_config_takes():
    """`section.key: value`, as the docs write a setting, loads as a --set of it would."""
    from arm_reach.config import load_config
    docs = ["README.md", "docs/DESIGN.md", "docs/ASSETS.md"]
    pattern = (r"`((?:env|agent|curriculum|story|memory|layout|evaluation|recording)"
               r"\.[a-z_]+): ([^`]+)`")
    settings = {m for d in docs for m in re.findall(pattern, (ROOT / d).read_text())}
    assert len(settings) >= 5
    for key, value in sorted(settings):
        config = load_config("paper", [f"{key}={value}"])
        node = config
        for part in key.split("."):
            node = getattr(node, part)
        assert str(node).lower() == value.lower(), (key, value, node)
