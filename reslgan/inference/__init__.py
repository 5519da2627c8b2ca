"""Torch-free inference: the output stage (``output``), G and R in numpy (``nets``), a loaded model (``engine``),
a clip or a file stylised (``stylize``), folders of them (``batch``) and one frame at a time (``streaming``).

Nothing here imports torch or scipy: these run with numpy alone (and PyYAML for rig files), e.g. inside
Blender's Python. They may import the motion, skeleton and data-stage modules of ``reslgan`` (retarget,
features, footfix, pace, posture), never evaluation or training.
"""
