"""reslgan: Res-LGAN (residual LSTM GAN) motion style transfer on CMU motion capture."""

__version__ = "0.2.0"
