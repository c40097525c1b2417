"""``trustgame monitor``: a read-only live view of a sessions folder for the researcher: ``model`` (one poll,
no Textual), ``alerts`` (what to act on), ``render`` (the words and cells), the screens and the App."""
