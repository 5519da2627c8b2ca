"""The evaluation stage: metrics, the style/action judges, baselines, figures, the report and the seed summary.
May import every other stage (it measures what they make); nothing but the CLI imports it.

Modules (import the one you need; only ``classifiers`` and ``run`` import torch):

* ``metrics``: pure numpy metrics (content preservation, bone lengths, foot skating, key-joint spectra,
  Fréchet distance);
* ``classifiers``: the style and action classifiers trained on real windows (SRA, CRA, FMD features);
* ``figures``: the paper's Figs. 5-7, metric bars and training curves (matplotlib Agg);
* ``report``: Markdown/CSV/HTML tables, summary.md and the self-contained report.html;
* ``run``: the evaluation stage, ``evaluate(...)``, called by ``workflow/scripts/evaluate.py``.
"""
