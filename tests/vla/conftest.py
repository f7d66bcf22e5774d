"""tests/vla: the openpi client needs the vla extra (websockets, msgpack); skip cleanly without.

A module-level ``importorskip`` in a conftest aborts collection when the folder is named on the
command line, so the folder's tests are left out of collection instead.
"""

import importlib.util

_MISSING = [m for m in ("websockets", "msgpack") if importlib.util.find_spec(m) is None]
collect_ignore_glob = ["test_*.py"] if _MISSING else []
