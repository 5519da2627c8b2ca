"""reslgan: Res-LGAN (residual LSTM GAN) motion style transfer on motion capture, torch-free at inference.

``reslgan.stylize(IN, STYLE, OUT)`` stylises a BVH file as ``reslgan stylize`` does (``reslgan.api``).
"""

from reslgan.api import load_model, stylize, stylize_motion
from reslgan.common import __version__

__all__ = ["__version__", "load_model", "stylize", "stylize_motion"]
