import sys
from pathlib import Path

# The project is used from its checkout (editable install); make the tests
# independent of how it was installed.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
