"""tests/vla: the openpi client needs the vla extra (websockets, msgpack); skip cleanly without."""

import pytest

for module in ("websockets", "msgpack"):
    pytest.importorskip(module)
