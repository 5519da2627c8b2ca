"""What every stage uses: atomic writes, the YAML presets and config merge (``presets/``), logs, plots.
Imports no other part of reslgan.
"""

__version__ = "0.4.0"  # the release (pyproject.toml's and CHANGELOG.md's newest entry; tests check they agree)
