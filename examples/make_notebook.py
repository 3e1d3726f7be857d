"""Make examples/quickstart.ipynb from examples/quickstart.py (its `# %%` cells), without
outputs; run it with `jupyter nbconvert --to notebook --execute --inplace`."""

import re
import sys
from pathlib import Path

import nbformat

src = Path(__file__).with_name("quickstart.py").read_text()
body = src.split('"""', 2)[2]
cells = []
for chunk in re.split(r"^# %%", body, flags=re.M)[1:]:
    head, _, text = chunk.partition("\n")
    if head.strip() == "[markdown]":
        cells.append(nbformat.v4.new_markdown_cell("\n".join(l[2:] if l.startswith("# ") else l.lstrip("#") for l in text.strip().splitlines())))
    else:
        cells.append(nbformat.v4.new_code_cell(text.strip()))
nb = nbformat.v4.new_notebook(cells=cells)
nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
nbformat.write(nb, sys.argv[1] if len(sys.argv) > 1 else Path(__file__).with_name("quickstart.ipynb"))
