"""Read-only replay of recorded sessions: ``load`` (pure model, no Textual) and the viewer ``app``."""

from trustgame.replay.load import MissionReplay, QuestionnaireScore, SessionReplay, SiteReplay, load_session

__all__ = ["MissionReplay", "QuestionnaireScore", "SessionReplay", "SiteReplay", "load_session"]
