"""The stylize stage, torch-free: the model file (``model_file``) and the bundled model (``bundled``), G and R in
numpy (``nets``), a loaded model (``engine``), the output stage (``output``), the stylize choices (``options``),
the input performer's posture (``posture``), pace (``pace``), the foot fix (``footfix``), a clip or a file
stylised (``stylize``), folders of them (``batch``), one frame at a time (``streaming``) and previews.

Nothing here imports torch or scipy: it runs with numpy alone (and PyYAML for rig files), e.g. inside
Blender's Python. It may import ``common``, ``mocap`` and ``data``, never ``train``, ``evaluate`` or ``release``.
"""
