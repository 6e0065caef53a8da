"""The README's quick start and .ci/run agree, and the examples run."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def quick_start():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start.*?```\n(.*?)```", text, re.S)
    assert block, "README.md has no quick-start code block"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    commands = quick_start()
    assert len(commands) == 2
    install_and_run, test = commands
    assert install_and_run.startswith("python -m pip install -e .") and "python -m modelgen" in install_and_run
    assert "[test]" in test and "pytest" in test
    ci = (ROOT / ".ci" / "run").read_text()
    assert f'TEST_CMD="{test}"' in ci
    assert 'eval "$TEST_CMD"' in ci


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")))
def test_example_runs(script):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script)], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
