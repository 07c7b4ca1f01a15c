"""Recognise agents' rollouts, record every step, and compute the paper's metrics from records."""

from evar.evaluation.metrics import fused_by_step, summarize
from evar.evaluation.rollout import Records, recognise

__all__ = ["Records", "fused_by_step", "recognise", "summarize"]
