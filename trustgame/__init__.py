"""trustgame: a terminal game for studies of trust in human-robot teaming.

Layers (imports point downwards only): ``cli`` → ``tui`` / ``analysis`` → ``study`` → ``engine``.
The engine is pure (no I/O, no Textual); see ``trustgame.engine``.
"""

__version__ = "0.1.0"
