"""Make the test-only renderers in this folder importable (tests use importlib mode, no packages)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
