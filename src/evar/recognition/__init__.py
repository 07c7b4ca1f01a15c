"""The query-box recognizer: model, training data shards, training, checkpoints, evaluation."""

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
    "QueryBoxRecognizer",
    "RecognizerConfig",
    "RecognizerOutput",
    "build_recognizer",
]
