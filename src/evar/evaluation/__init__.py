"""Run agents over episodes, record every step, and compute the paper's metrics from records."""

from evar.evaluation.metrics import fused_by_step, summarize
from evar.evaluation.rollout import Records, Views, observe, recognise, rollout

__all__ = ["Records", "Views", "fused_by_step", "observe", "recognise", "rollout", "summarize"]
