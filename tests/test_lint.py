"""Lint is part of the test suite: ``ruff check`` over src, tests and bench must be clean."""

import subprocess
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINTED = ('src', 'tests', 'bench')
# The venv's ruff (pinned in requirements-dev.txt); the configuration is in pyproject.toml.
RUFF = Path(sysconfig.get_path('scripts')) / 'ruff'


def test_ruff_check_is_clean():
    targets = [d for d in LINTED if (ROOT / d).is_dir()]
    assert RUFF.exists(), f'no ruff in this environment ({RUFF}): run scripts/setup_venv.sh'
    proc = subprocess.run(
        [str(RUFF), 'check', '--output-format', 'concise', *targets],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )
    report = proc.stdout + proc.stderr
    assert proc.returncode == 0, f'ruff check {" ".join(targets)} failed:\n{report}'
