"""Remote participants: SSH forced-command keys (:mod:`.ssh`) and browser serving (:mod:`.serve`, with the
wrong-code brake its tabs share in :mod:`.code_brake` and textual-serve's private API in
:mod:`.textual_serve_compat`); :mod:`.serve_process` runs a real serve for the bench and the tests."""
