"""The query-box recognizer: model, training data shards, training, checkpoints, evaluation."""

from evar.recognition.inference import Predictor, predict
from evar.recognition.model import (
    BACKBONES,
    HEADS,
    QueryBoxRecognizer,
    RecognizerConfig,
    RecognizerOutput,
    build_recognizer,
)

__all__ = [
    "BACKBONES",
    "HEADS",
    "Predictor",
    "QueryBoxRecognizer",
    "RecognizerConfig",
    "RecognizerOutput",
    "build_recognizer",
    "predict",
]
