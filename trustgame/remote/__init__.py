"""Remote participants: SSH forced-command keys (:mod:`.ssh`) and browser serving (:mod:`.serve`)."""
