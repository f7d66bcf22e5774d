"""The language server: JSON-RPC requests in, answers and diagnostics out, over two streams.

One reader thread turns the input into messages (or the errors a bad frame is answered with);
the main thread handles them in order and is the only one that writes. Diagnostics are
published when a document opens, and after a change once no further message has arrived for
:data:`DEBOUNCE_S` (typing fast lints once, not once per key); a request about a document
with unpublished changes lints it first. Nothing a client sends ends the server but ``exit``
and the end of the input: a malformed frame, bad JSON, an unknown method or bad params is
answered with a JSON-RPC error, and a bug of ours in a handler with an internal error.
"""

from __future__ import annotations

import io
import queue
import re
import sys
import threading
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

from recospec import __version__
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.loader import LoadResult, load
from recospec.lang.lsp import completion, features
from recospec.lang.lsp.index import Index, build
from recospec.lang.lsp.protocol import (
    INTERNAL_ERROR,
    INVALID_PARAMS,
    INVALID_REQUEST,
    METHOD_NOT_FOUND,
    SERVER_NOT_INITIALIZED,
    EndOfStream,
    RpcError,
    encode,
    parse_message,
    read_frame,
)
from recospec.lang.lsp.text import Document, uri_to_path

DEBOUNCE_S = 0.2

CAPABILITIES = {
    "positionEncoding": "utf-16",
    "textDocumentSync": {"openClose": True, "change": 2, "save": {"includeText": False}},
    "hoverProvider": True,
    "definitionProvider": True,
    "completionProvider": {"triggerCharacters": [".", " ", '"', ":", ",", "("]},
}


class Server:
    def __init__(self, out: BinaryIO, search_path: Sequence[str | Path] = ()):
        self.out = out
        self.search_path = [Path(p) for p in search_path]
        self.docs: dict[str, Document] = {}
        self.current: dict[str, tuple[LoadResult, Index, bool]] = {}  # result, index, exact
        self.good: dict[str, tuple[LoadResult, Index]] = {}  # the last version that loaded
        self.dirty: set[str] = set()
        self.initialized = self.shutting_down = self.exited = False
        self.exit_code = 1

    # ---- output ---------------------------------------------------------------------------

    def send(self, message: dict) -> None:
        if self.exited:
            return
        try:
            self.out.write(encode(message))
            self.out.flush()
        except (OSError, ValueError):  # the client went away: nothing left to serve
            self.exited = True
            self.exit_code = 1

    def notify(self, method: str, params: dict) -> None:
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    # ---- dispatch -------------------------------------------------------------------------

    def dispatch(self, message: dict) -> None:
        method = message.get("method")
        if method is None:
            return  # a response to a request of ours: we send none
        is_request = "id" in message
        request_id = message.get("id")
        try:
            result = self.call(method, message.get("params"), is_request)
        except RpcError as exc:
            if is_request:
                self.send(RpcError(exc.code, exc.message, request_id).response())
            return
        except Exception as exc:  # noqa: BLE001 - a bug of ours must not end the session
            traceback.print_exc(file=sys.stderr)
            if is_request:
                self.send(RpcError(INTERNAL_ERROR, f"expected {method} to finish, found "
                                   f"{type(exc).__name__}: {exc}"[:500], request_id).response())
            return
        if is_request:
            self.send({"jsonrpc": "2.0", "id": request_id, "result": result})

    def call(self, method: str, params: Any, is_request: bool) -> Any:
        if method == "exit":
            self.exited = True
            self.exit_code = 0 if self.shutting_down else 1
            return None
        if not self.initialized and method != "initialize":
            raise RpcError(SERVER_NOT_INITIALIZED, f"expected initialize first, found {method}")
        if self.shutting_down:
            raise RpcError(INVALID_REQUEST, f"expected exit after shutdown, found {method}")
        handler = HANDLERS.get(method)
        if handler is None:
            if is_request:
                raise RpcError(METHOD_NOT_FOUND, f"expected a method this server has, found "
                               f"{method[:100]!r}")
            return None  # notifications we do not handle ($/setTrace, ...) are ignored
        if params is not None and not isinstance(params, dict):
            raise RpcError(INVALID_PARAMS, "expected an object as params")
        return handler(self, params or {})

    # ---- lifecycle ------------------------------------------------------------------------

    def initialize(self, params: dict) -> dict:
        if self.initialized:
            raise RpcError(INVALID_REQUEST, "expected one initialize, found a second")
        options = params.get("initializationOptions")
        if isinstance(options, dict) and isinstance(options.get("searchPath"), list):
            self.search_path += [Path(p) for p in options["searchPath"] if isinstance(p, str)]
        self.initialized = True
        return {"capabilities": CAPABILITIES,
                "serverInfo": {"name": "recospec", "version": __version__}}

    def shutdown(self, params: dict) -> None:
        self.shutting_down = True

    # ---- documents ------------------------------------------------------------------------

    def did_open(self, params: dict) -> None:
        item = _field(params, "textDocument", dict)
        uri, text = _field(item, "uri", str), _field(item, "text", str)
        version = item.get("version") if isinstance(item.get("version"), int) else 0
        self.docs[uri] = Document(uri, uri_to_path(uri), text, version)
        self.analyse(uri)

    def did_change(self, params: dict) -> None:
        doc = self.document(params)
        changes = _field(params, "contentChanges", list)
        for change in changes:
            doc.apply(change)
        version = params["textDocument"].get("version")
        if isinstance(version, int):
            doc.version = version
        self.dirty.add(doc.uri)

    def did_save(self, params: dict) -> None:
        self.document(params)
        self.dirty.update(self.docs)  # a saved file may be imported by another open one

    def did_close(self, params: dict) -> None:
        uri = _field(_field(params, "textDocument", dict), "uri", str)
        self.docs.pop(uri, None)
        self.current.pop(uri, None)
        self.good.pop(uri, None)
        self.dirty.discard(uri)
        self.notify("textDocument/publishDiagnostics", {"uri": uri, "diagnostics": []})

    def document(self, params: dict) -> Document:
        uri = _field(_field(params, "textDocument", dict), "uri", str)
        doc = self.docs.get(uri)
        if doc is None:
            raise RpcError(INVALID_PARAMS, f"expected an open document, found {uri[:200]!r}")
        return doc

    def analyse(self, uri: str) -> None:
        doc = self.docs[uri]
        self.dirty.discard(uri)
        try:
            result = load(doc.path, self.search_path, text=doc.text)
            index = build(result.spec, result.sources)
        except Exception as exc:  # noqa: BLE001 - a bug of ours: say so in the editor
            traceback.print_exc(file=sys.stderr)
            result = LoadResult(None, [Diagnostic(
                code="internal-error", level="error",
                message=f"expected the checks to finish, found {type(exc).__name__}: {exc}"[:300],
                hint="this is a bug in recospec, not in the spec; please report it")])
            index = Index()
        self.current[uri] = (result, index, result.spec is not None)
        if result.spec is not None:
            self.good[uri] = (result, index)
        elif uri not in self.good:
            self.good[uri] = self.imports_only(doc)
        self.notify("textDocument/publishDiagnostics", {
            "uri": uri, "version": doc.version,
            "diagnostics": features.diagnostics(doc, result, self.search_path)})

    def imports_only(self, doc: Document) -> tuple[LoadResult, Index]:
        """For a document that has not parsed yet: what its imports declare, so that completion
        and hover still know the library's names."""
        lines = re.findall(r'(?m)^[ \t]*import[ \t]+"[^"\n]*"', doc.text)
        try:
            result = load(doc.path, self.search_path, text="\n".join(lines) + "\n", check=False)
            return result, build(result.spec, result.sources)
        except Exception:  # noqa: BLE001 - best effort: no names then
            traceback.print_exc(file=sys.stderr)
            return LoadResult(None), Index()

    def flush(self) -> None:
        for uri in sorted(self.dirty):
            if uri in self.docs:
                self.analyse(uri)
        self.dirty.clear()

    def state(self, params: dict) -> tuple[Document, dict, LoadResult, Index, bool]:
        doc = self.document(params)
        position = _field(params, "position", dict)
        doc.offset(position)  # validates it
        if doc.uri in self.dirty:
            self.analyse(doc.uri)
        result, index, exact = self.current[doc.uri]
        if not exact and doc.uri in self.good:
            result, index = self.good[doc.uri]
        return doc, position, result, index, exact

    # ---- features -------------------------------------------------------------------------

    def hover(self, params: dict):
        doc, position, _, index, exact = self.state(params)
        return features.hover(doc, index, position, exact)

    def definition(self, params: dict):
        doc, position, result, index, exact = self.state(params)
        return features.definition(doc, index, position, exact, result, self.search_path)

    def completion(self, params: dict):
        doc, position, result, index, _ = self.state(params)
        items = completion.complete(doc, position, index, result.spec, self.search_path)
        return {"isIncomplete": False, "items": items}


HANDLERS = {
    "initialize": Server.initialize,
    "initialized": lambda self, params: None,
    "shutdown": Server.shutdown,
    "textDocument/didOpen": Server.did_open,
    "textDocument/didChange": Server.did_change,
    "textDocument/didSave": Server.did_save,
    "textDocument/didClose": Server.did_close,
    "textDocument/hover": Server.hover,
    "textDocument/definition": Server.definition,
    "textDocument/completion": Server.completion,
}


def _field(params: Any, name: str, kind: type):
    value = params.get(name) if isinstance(params, dict) else None
    if not isinstance(value, kind):
        raise RpcError(INVALID_PARAMS, f"expected '{name}' ({kind.__name__}) in params")
    return value


def _read(stream: BinaryIO, inbox: queue.Queue) -> None:
    while True:
        try:
            inbox.put(("message", parse_message(read_frame(stream))))
        except RpcError as exc:
            inbox.put(("error", exc))
        except EndOfStream:
            break
        except Exception:  # noqa: BLE001 - e.g. the stream broke: treat as its end
            traceback.print_exc(file=sys.stderr)
            break
    inbox.put(("end", None))


def _unlocked(stream: BinaryIO) -> BinaryIO:
    """The raw file under a buffered stdin: the reader thread may still be blocked in a read
    when the server exits, and a buffered reader's lock would then abort the interpreter's
    shutdown. Reading the raw file takes no lock (headers are read a byte at a time)."""
    try:
        return io.FileIO(stream.fileno(), "rb", closefd=False)
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        return stream  # an in-memory stream (tests)


def serve(stdin: BinaryIO, stdout: BinaryIO, search_path: Sequence[str | Path] = ()) -> int:
    """Serve until ``exit`` (0 after ``shutdown``, else 1) or the end of ``stdin`` (the same)."""
    server = Server(stdout, search_path)
    inbox: queue.Queue = queue.Queue()
    threading.Thread(target=_read, args=(_unlocked(stdin), inbox), daemon=True).start()
    while not server.exited:
        try:
            kind, item = inbox.get(timeout=DEBOUNCE_S if server.dirty else None)
        except queue.Empty:
            server.flush()
            continue
        if kind == "end":
            return 0 if server.shutting_down else 1
        if kind == "error":
            server.send(item.response())
            continue
        server.dispatch(item)
    return server.exit_code
