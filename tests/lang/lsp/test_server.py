"""``recospec lsp`` as an editor sees it: a real server process, JSON-RPC over its stdio.

Diagnostics on open and as the text changes, hover, go to definition across an import,
completion, and what garbage input gets (errors, never a crash).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .client import Client, position

LIB = """\
# A library beside the task.
import "stdlib.reco"

kind crate { mass: number = 0.1 }

gate lifted(o: object)
  "The object is above the table."
  = pos(o).z > 0.45
"""

TASK = """\
import "lib.reco"
import "stdlib.reco"

task pick {
  instruction "Pick up the cube."
  components reach
  stage reach { aliases "approach" }
  stage lift
  entity hand: gripper
  entity cube: object
  entity box: crate
  success lifted(cube)
  failure missed {
    stages reach
    role g: gripper
    role o: object where not lifted(o) and box.mass > 0
    bind reach(g, o)
  }
}

component reach(g: gripper, o: object)
  "Distance progress of the gripper to the object."
  = -norm(pos(g) - pos(o))
"""


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ws")
    (root / "lib.reco").write_text(LIB, encoding="utf-8")
    (root / "task.reco").write_text(TASK, encoding="utf-8")
    return root


@pytest.fixture(scope="module")
def client(workspace, tmp_path_factory):
    c = Client(env={"RECOSPEC_CACHE_DIR": str(tmp_path_factory.mktemp("cache"))})
    c.initialize()
    yield c
    assert c.close() == 0


def doc(path: Path) -> dict:
    return {"uri": path.as_uri()}


def test_initialize_announces_the_features():
    c = Client()
    try:
        caps = c.initialize()["result"]["capabilities"]
        assert caps["positionEncoding"] == "utf-16"
        assert caps["hoverProvider"] and caps["definitionProvider"]
        assert "." in caps["completionProvider"]["triggerCharacters"]
        assert caps["textDocumentSync"]["change"] == 2
    finally:
        assert c.close() == 0  # shutdown then exit: status 0


def test_exit_without_shutdown_is_status_1_and_the_end_of_input_too():
    c = Client()
    c.initialize()
    c.notify("exit")
    assert c.proc.wait(timeout=30) == 1
    c.close()
    c = Client()
    c.proc.stdin.close()
    assert c.proc.wait(timeout=30) == 1
    c.close()


def test_a_clean_file_has_no_diagnostics(client, workspace):
    assert client.open((workspace / "task.reco").as_uri(), TASK) == []


def test_diagnostics_on_open_and_as_the_text_changes(client, workspace):
    uri = (workspace / "typed.reco").as_uri()
    broken = TASK.replace("stages reach", "stages approach")
    (diag,) = client.open(uri, broken)
    assert diag["code"] == "undefined-stage" and diag["severity"] == 1
    assert diag["source"] == "recospec"
    assert diag["range"] == {"start": position(broken, "approach", nth=1),
                             "end": position(broken, "approach", 8, nth=1)}
    assert "alias of stage 'reach'" in diag["message"]  # the hint travels with the message
    # an incremental change: replace "approach" (in `stages approach`) by "lift"
    start = position(broken, "approach", nth=1)
    end = position(broken, "approach", 8, nth=1)
    client.notify("textDocument/didChange", {
        "textDocument": {"uri": uri, "version": 2},
        "contentChanges": [{"range": {"start": start, "end": end}, "text": "lift"}]})
    published = client.notification("textDocument/publishDiagnostics", uri)["params"]
    assert published["version"] == 2
    codes = [d["code"] for d in published["diagnostics"]]
    assert codes == ["unreachable-gate"] or codes == []  # lift: a stage, no gate names it
    # a whole-text change with a syntax error
    client.notify("textDocument/didChange", {
        "textDocument": {"uri": uri, "version": 3},
        "contentChanges": [{"text": TASK.replace("task pick {", "task pick")}]})
    (syntax,) = client.notification("textDocument/publishDiagnostics", uri)["params"]["diagnostics"]
    assert syntax["code"] == "syntax-unexpected-token" and syntax["range"]["start"]["line"] == 4
    client.notify("textDocument/didClose", {"textDocument": {"uri": uri}})
    closed = client.notification("textDocument/publishDiagnostics", uri)["params"]
    assert closed["diagnostics"] == []


def test_notes_become_related_information(client, workspace):
    uri = (workspace / "noimport.reco").as_uri()
    text = TASK.replace('import "lib.reco"\n', "")
    (diag,) = client.open(uri, text)  # crate and lifted are undefined: one cause
    assert diag["code"] == "undefined-kind" and 'add import "lib.reco"' in diag["message"]
    assert diag["range"]["start"] == position(text, "crate")
    related = diag["relatedInformation"]
    assert [r["location"]["uri"] for r in related] == [uri, uri]
    assert "kinds crate (1 use)" in related[0]["message"]
    assert "gates and defs lifted (2 uses)" in related[1]["message"]
    assert related[1]["location"]["range"]["start"] == position(text, "lifted(cube)")


def test_a_problem_in_an_imported_file_is_shown_at_its_import(client, tmp_path):
    (tmp_path / "broken.reco").write_text("kind k {\n", encoding="utf-8")
    uri = (tmp_path / "user.reco").as_uri()
    (diag,) = client.open(uri, 'import "broken.reco"\n')
    assert diag["code"] == "syntax-unexpected-eof"
    assert diag["message"].startswith("in imported broken.reco:2:1: ")
    assert diag["range"]["start"] == {"line": 0, "character": 0}
    assert diag["relatedInformation"][0]["location"]["uri"] == (tmp_path / "broken.reco").as_uri()


def test_columns_are_utf16_code_units(client, workspace):
    uri = (workspace / "emoji.reco").as_uri()
    text = 'kind k\ntask t { instruction "\U0001f600\U0001f600" nope }\n'
    (diag,) = client.open(uri, text)
    # 'nope' follows two emoji: 26 characters into the line, 28 UTF-16 code units
    assert diag["range"] == {"start": {"line": 1, "character": 28},
                             "end": {"line": 1, "character": 32}}
    assert diag["range"]["start"] == position(text, "nope")


def hover_text(client, path: Path, text: str, needle: str, offset: int = 1, nth: int = 0) -> str:
    response = client.request("textDocument/hover", {
        "textDocument": doc(path), "position": position(text, needle, offset, nth)})
    result = response["result"]
    return result["contents"]["value"] if result else ""


def test_hover_shows_signature_and_doc_string(client, workspace):
    path = workspace / "task.reco"
    client.open(path.as_uri(), TASK)
    gate = hover_text(client, path, TASK, "lifted(cube)")
    assert "gate lifted(o: object) -> bool" in gate and "above the table" in gate
    assert "lib.reco:6" in gate
    component = hover_text(client, path, TASK, "reach(g, o)")
    assert "component reach(g: gripper, o: object) -> number" in component
    assert "Distance progress" in component
    entity = hover_text(client, path, TASK, "cube)")
    assert "entity cube: object" in entity
    role = hover_text(client, path, TASK, "o: object", 0)
    assert "role o: object" in role and "where not lifted(o)" in role
    attribute = hover_text(client, path, TASK, "mass >")
    assert "mass: number = 0.1" in attribute
    stage = hover_text(client, path, TASK, "stages reach", 8)
    assert "stage reach" in stage and '"approach"' in stage
    builtin = hover_text(client, path, TASK, "norm(")
    assert "builtin norm(vector) -> number" in builtin
    nothing = client.request("textDocument/hover", {
        "textDocument": doc(path), "position": {"line": 2, "character": 0}})
    assert nothing["result"] is None


def definition(client, path: Path, text: str, needle: str, offset: int = 1, nth: int = 0):
    return client.request("textDocument/definition", {
        "textDocument": doc(path), "position": position(text, needle, offset, nth)})["result"]


def test_definition_across_imports(client, workspace):
    path = workspace / "task.reco"
    client.open(path.as_uri(), TASK)
    gate = definition(client, path, TASK, "lifted(cube)")
    assert gate["uri"] == (workspace / "lib.reco").as_uri()
    assert gate["range"]["start"] == position(LIB, "lifted")
    kind = definition(client, path, TASK, "crate")
    assert kind["uri"] == (workspace / "lib.reco").as_uri()
    assert kind["range"]["start"] == position(LIB, "crate")
    stdlib_kind = definition(client, path, TASK, "object", nth=0)
    assert stdlib_kind["uri"].endswith("/stdlib.reco")
    near_stdlib = definition(client, path, TASK, "stdlib.reco")  # the import itself
    assert near_stdlib["uri"].endswith("/stdlib.reco")
    role = definition(client, path, TASK, "reach(g, o)", 6)
    assert role["uri"] == path.as_uri() and role["range"]["start"] == position(TASK, "g: gripper")
    stage = definition(client, path, TASK, "stages reach", 8)
    assert stage["range"]["start"] == position(TASK, "reach {", 0)
    component = definition(client, path, TASK, "components reach", 12)
    assert component["range"]["start"] == position(TASK, "reach(g: gripper")
    assert definition(client, path, TASK, "norm(") is None  # a builtin has no source


def labels(client, path: Path, text: str, needle: str, offset: int) -> list[str]:
    response = client.request("textDocument/completion", {
        "textDocument": doc(path), "position": position(text, needle, offset)})
    return [item["label"] for item in response["result"]["items"]]


def test_completion_knows_what_may_stand_there(client, workspace):
    path = workspace / "complete.reco"
    text = TASK
    client.open(path.as_uri(), text)
    components = labels(client, path, text, "components reach", 11)
    assert "reach" in components and "dist" in components and "lifted" not in components
    stages = labels(client, path, text, "stages reach", 7)
    assert set(stages) == {"reach", "lift"}
    roles = labels(client, path, text, "bind reach(g", 11)
    assert roles == ["g", "o"]
    in_filter = labels(client, path, text, "where not lifted", 10)
    assert {"g", "o", "hand", "cube", "lifted", "holding", "norm", "and"} <= set(in_filter)
    kinds = labels(client, path, text, "role g: gripper", 8)
    assert {"gripper", "object", "receptacle", "crate"} <= set(kinds)
    attributes = labels(client, path, text, "box.mass", 4)
    assert attributes == ["mass"]
    keywords = labels(client, path, text, "  stage lift\n", 2)
    assert {"entity", "failure", "success", "components"} <= set(keywords)
    gate_rule = TASK.replace("    bind reach(g, o)\n",
                             "    bind reach(g, o) {\n      gate reach: \n    }\n")
    gated = workspace / "gated.reco"
    client.open(gated.as_uri(), gate_rule)
    in_gate = labels(client, gated, gate_rule, "gate reach: ", 12)
    assert {"g", "o", "hand", "cube", "near"} <= set(in_gate)
    stage_of_gate = labels(client, gated, gate_rule, "gate reach: ", 5)
    assert set(stage_of_gate) == {"reach", "lift", "*"}
    failure_keywords = labels(client, path, text, "    role g", 4)
    assert {"role", "stages", "bind", "mask"} <= set(failure_keywords)
    assert "entity" not in failure_keywords


def test_completion_while_the_file_does_not_parse(client, workspace):
    path = workspace / "typing.reco"
    client.open(path.as_uri(), TASK)
    text = TASK.replace("    stages reach\n", "    stages reach\n    role x: object from \n")
    client.notify("textDocument/didChange", {"textDocument": {"uri": path.as_uri(), "version": 2},
                                             "contentChanges": [{"text": text}]})
    found = labels(client, path, text, "from \n", 5)  # the last version that loaded knows them
    assert {"hand", "cube", "box"} <= set(found)
    # opened broken, never loaded: the imports still give the library's names
    broken = TASK.replace("  stage lift\n", "  stage lift\n  goal cube ->\n")
    other = workspace / "broken.reco"
    assert client.open(other.as_uri(), broken)[0]["code"] == "syntax-unexpected-token"
    components = labels(client, other, broken, "components reach", 11)
    assert {"dist", "grasp", "reach"} <= set(components)
    kinds = labels(client, other, broken, "entity box: crate", 12)
    assert {"crate", "gripper"} <= set(kinds)


def test_completion_of_failure_names_and_imports(client, workspace):
    path = workspace / "names.reco"
    text = TASK.replace("  failure missed {", "  failure \n  failure missed {")
    client.open(path.as_uri(), text)
    failures = labels(client, path, text, "  failure \n", 10)
    assert "fallen_can_on_table" in failures and "missed" not in failures
    text2 = 'import "\n'
    path2 = workspace / "imports.reco"
    client.open(path2.as_uri(), text2)
    files = labels(client, path2, text2, 'import "', 8)
    assert {"lib.reco", "task.reco", "stdlib.reco"} <= set(files)


# ---- bad input ---------------------------------------------------------------------------------


def raw_frame(body: bytes) -> bytes:
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def test_garbage_gets_errors_and_the_server_keeps_serving(tmp_path):
    c = Client(env={"RECOSPEC_CACHE_DIR": str(tmp_path)})
    try:
        c.write_raw(raw_frame(b"{not json"))
        assert c.receive()["error"]["code"] == -32700
        c.write_raw(raw_frame(b"[1, 2]"))
        assert c.receive()["error"]["code"] == -32600
        c.write_raw(raw_frame(json.dumps({"jsonrpc": "2.0", "id": 7, "method": "x"}).encode()))
        assert c.receive() == {"jsonrpc": "2.0", "id": 7, "error": {
            "code": -32002, "message": "expected initialize first, found x"}}
        c.write_raw(b"Content-Type: text/plain\r\n\r\n")  # no Content-Length
        assert c.receive()["error"]["code"] == -32700
        c.write_raw(b"Content-Length: many\r\n\r\n")
        assert c.receive()["error"]["code"] == -32700
        c.write_raw(raw_frame(b"\xff\xfe"))  # not UTF-8
        assert c.receive()["error"]["code"] == -32700
        c.initialize()
        assert c.request("no/such/method")["error"]["code"] == -32601
        assert c.request("textDocument/hover", [1])["error"]["code"] == -32602
        assert c.request("textDocument/hover", {"textDocument": {"uri": "file:///nope.reco"},
                                                "position": {"line": 0, "character": 0}}
                         )["error"]["code"] == -32602
        assert c.request("textDocument/hover", {"textDocument": {"uri": 3}})["error"]["code"] \
            == -32602
        c.notify("textDocument/didOpen", {"textDocument": "not an object"})  # ignored
        c.write_raw(raw_frame(json.dumps({"jsonrpc": "2.0", "id": True, "method": "x"}).encode()))
        assert c.receive()["error"]["code"] == -32600
        deep = b"[" * 100000 + b"]" * 100000
        c.write_raw(raw_frame(deep))
        assert c.receive()["error"]["code"] in (-32700, -32600)
        # still serving: a document opens and gets its diagnostics
        uri = (tmp_path / "ok.reco").as_uri()
        assert c.open(uri, "kind k\n") == []
    finally:
        assert c.close() == 0


def test_a_huge_message_is_refused_and_skipped(tmp_path):
    from recospec.lang.lsp.protocol import MAX_MESSAGE_BYTES

    c = Client(env={"RECOSPEC_CACHE_DIR": str(tmp_path)})
    try:
        c.initialize()
        size = MAX_MESSAGE_BYTES + 10
        c.write_raw(b"Content-Length: %d\r\n\r\n" % size)
        chunk = b" " * (1 << 20)
        for _ in range(size // len(chunk)):
            c.write_raw(chunk)
        c.write_raw(b" " * (size % len(chunk)))
        error = c.receive()["error"]
        assert error["code"] == -32600 and str(MAX_MESSAGE_BYTES) in error["message"]
        assert c.request("shutdown") == {"jsonrpc": "2.0", "id": c.next_id, "result": None}
        c.notify("exit")
        assert c.proc.wait(timeout=30) == 0
    finally:
        c.close()


def test_a_document_over_the_size_limit_is_a_diagnostic(tmp_path):
    c = Client(env={"RECOSPEC_CACHE_DIR": str(tmp_path)})
    try:
        c.initialize()
        (diag,) = c.open((tmp_path / "big.reco").as_uri(), "#" * (2 * 1024 * 1024 + 1))
        assert diag["code"] == "syntax-too-large"
    finally:
        assert c.close() == 0


def test_requests_after_shutdown_are_refused():
    c = Client()
    c.initialize()
    assert c.request("shutdown")["result"] is None
    assert c.request("textDocument/hover", {})["error"]["code"] == -32600
    c.notify("exit")
    assert c.proc.wait(timeout=30) == 0
    c.close()


def test_the_server_imports_nothing_heavy():
    import subprocess
    import sys

    code = ("import sys; import recospec.cli.commands.lsp, recospec.lang.lsp.server; "
            "heavy = [m for m in ('torch', 'mujoco', 'gymnasium') if m in sys.modules]; "
            "print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
