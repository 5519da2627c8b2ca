"""Torch-free inference: the output stage (``output``), G and R in numpy (``nets``), a loaded model (``engine``).

Nothing here imports torch or scipy: ``reslgan stylize``, ``reslgan.batch`` and ``reslgan.streaming`` run
with numpy alone (and PyYAML for rig files), e.g. inside Blender's Python.
"""
