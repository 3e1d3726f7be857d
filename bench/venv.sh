#!/usr/bin/env bash
# Source me: makes bench/.venv with the reference tools the benchmarks compare against.
# Only the benchmarks and fixture scripts need Python; the Rust build and tests never do.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -x "$here/.venv/bin/python" ]; then
  python3 -m venv "$here/.venv"
fi
# An older venv may lack a tool added since: install whatever does not import.
if ! "$here/.venv/bin/python" -c 'import numpy, scipy, pandas, pyarrow, sklearn, lightgbm, nptdms' 2>/dev/null; then
  "$here/.venv/bin/pip" install -q numpy scipy pandas pyarrow scikit-learn lightgbm npTDMS
fi
PY="$here/.venv/bin/python"
export PY
