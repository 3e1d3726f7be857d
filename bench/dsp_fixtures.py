"""Regenerate the extra dsp fixtures in crates/slipsense/tests/data/ (scipy.signal sosfiltfilt of
orders 3 and 6 at 10 kHz and order 4 at 25 kHz, on the x column of the shared
sosfiltfilt_order4_400hz_fs10k.csv). The Rust tests never run this; they read the committed CSV.

Usage: python3 bench/dsp_fixtures.py   (creates bench/.venv with numpy+scipy when absent)
"""
import os
import subprocess
import sys
from pathlib import Path

here = Path(__file__).resolve().parent
venv_py = here / ".venv" / "bin" / "python"
if Path(sys.executable).resolve() != venv_py.resolve() and os.environ.get("DSP_FIXTURES_IN_VENV") != "1":
    if not venv_py.exists():
        subprocess.check_call([sys.executable, "-m", "venv", str(here / ".venv")])
        subprocess.check_call([str(venv_py), "-m", "pip", "install", "-q", "numpy", "scipy"])
    os.environ["DSP_FIXTURES_IN_VENV"] = "1"
    os.execv(str(venv_py), [str(venv_py), __file__])

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy import signal  # noqa: E402

data = here.parent / "crates" / "slipsense" / "tests" / "data"
x = np.loadtxt(data / "sosfiltfilt_order4_400hz_fs10k.csv", delimiter=",", skiprows=1)[:, 0]
cols = {"x": x}
for name, (n, fc, fs) in {"y_o3_fc400_fs10k": (3, 400, 10_000), "y_o6_fc1000_fs10k": (6, 1000, 10_000),
                          "y_o4_fc400_fs25k": (4, 400, 25_000)}.items():
    cols[name] = signal.sosfiltfilt(signal.butter(n, fc, output="sos", fs=fs), x)
out = data / "sosfiltfilt_more.csv"
with open(out, "w") as f:
    f.write(f"# scipy {scipy.__version__} sosfiltfilt(butter(N, fc, output='sos', fs=fs), x)\n")
    f.write(",".join(cols) + "\n")
    for row in zip(*cols.values()):
        f.write(",".join(repr(float(v)) for v in row) + "\n")
print(out)
