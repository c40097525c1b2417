"""Reusable widgets of the trustgame TUI."""

from trustgame.tui.widgets.likert import LikertScale
from trustgame.tui.widgets.rating_scale import RatingScale
from trustgame.tui.widgets.researcher_panel import ResearcherPanel
from trustgame.tui.widgets.trust_slider import TrustSlider

__all__ = ["LikertScale", "RatingScale", "ResearcherPanel", "TrustSlider"]
