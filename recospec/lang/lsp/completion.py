"""Completion: the names that may stand where the cursor is.

The context is read from the text before the cursor, not from a parse, because the text being
typed rarely parses: the brackets still open (``task pick {`` then ``failure missed {``) say
which task and failure the cursor is in, and the statement being written (``components ...``,
``stages ...``, ``role o: object from ...``, ``gate grasp: ...``) what it expects. The names come
from the last version of the spec that loaded (so imported components, gates and kinds are
there) and from the declarations written in the current text since.

| After | Completes |
| --- | --- |
| `components`, `mask`, `bind` | components (a bind's arguments: the failure's roles, or the task's entities) |
| `stages`, `off`, `complete`, `gate` before `:` | the task's stages |
| `entity x:`, `role r:`, `(p:` `|` | kinds |
| `from`, `goal` | the task's entities and classes (and their aliases after `from`) |
| `failure` | failures of other tasks and of the shipped specs that this task lacks |
| an expression | names in scope (parameters; roles; entities), components, gates, defs, builtins, `and`, ... |
| `e.` | the attributes of `e`'s kinds; `.x .y .z` after a call |
| `import "` | the `.reco` files beside the file, on the search path and shipped |
| a new line | the keywords of the enclosing block |
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from recospec import safeio
from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.lint.tasks import REGULARIZERS
from recospec.lang.lsp.index import Index
from recospec.lang.lsp.text import Document
from recospec.lang.parser import unclosed_brackets
from recospec.lang.shipped import shipped_specs_dir
from recospec.lang.sources import MAX_SOURCE_BYTES

# LSP CompletionItemKind
ITEM_KIND = {"component": 3, "gate": 3, "def": 3, "builtin": 3, "param": 6, "role": 6,
             "entity": 6, "variable": 6, "class": 7, "attribute": 10, "stage": 20, "failure": 23,
             "kind": 25, "keyword": 14, "file": 17, "type": 25, "regularizer": 12}

BLOCK_KEYWORDS = {
    "top": ("import", "kind", "component", "gate", "def", "task"),
    "task": ("instruction", "components", "min_confidence", "entity", "class", "goal", "stage",
             "mask", "regularize", "success", "rubric", "bind", "failure"),
    "failure": ("aliases", "description", "stages", "complete", "role", "mask", "bind", "start"),
    "start": ("entity", "on", "in", "beside", "held", "pose", "progress", "hook"),
    "bind": ("gate", "off"),
    "rubric": ("credit", "complete"),
    "entity": ("aliases",),
    "class": ("aliases",),
    "stage": ("aliases",),
    "kind": (),
}
EXPRESSION_WORDS = ("and", "or", "not", "true", "false", "all", "any", "count", "sum")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_CONTINUES = re.compile(r"(\band|\bor|\bnot|\bwhere|\bwhen|\bchoose\s+\w+|[-+*/(,=<>:|])\s*$")


def complete(doc: Document, position: dict, index: Index, spec: ir.Spec | None,
             search_path: Sequence[Path]) -> list[dict]:
    before = doc.text[: doc.offset(position)]
    line = before.rsplit("\n", 1)[-1]
    if "#" in _outside_strings(line):
        return []
    if line.count('"') % 2 == 1:  # inside a string
        if re.match(r'\s*import\s+"[^"]*$', line):
            return _files(doc, search_path)
        return []
    ctx = _Context(doc, before, spec, index)
    return ctx.items()


def _outside_strings(line: str) -> str:
    return re.sub(r'"([^"\\]|\\.)*"?', '""', line)


class _Context:
    def __init__(self, doc: Document, before: str, spec: ir.Spec | None, index: Index):
        self.doc, self.before, self.spec, self.index = doc, before, spec, index
        lines = before.split("\n")
        opened = unclosed_brackets(before)
        braces = [(ln, col) for ch, ln, col in opened if ch == "{"]
        self.heads = [lines[ln - 1][: col - 1].strip() for ln, col in braces]
        self.block = _block_of(self.heads[-1]) if self.heads else "top"
        self.task = _named(self.heads, "task")
        self.failure = _named(self.heads, "failure")
        bind = re.match(r"bind\s+\w+\s*\(([^)]*)\)", self.heads[-1]) if self.heads else None
        self.bound = [a.strip() for a in bind.group(1).split(",") if a.strip()] if bind else []
        start_line = braces[-1][0] if braces else 1
        self.statement, self.continues = _statement(lines, start_line, self.block)

    # ---- names ----------------------------------------------------------------------------

    def spec_task(self) -> ir.TaskDecl | None:
        return self.spec.task(self.task) if self.spec is not None and self.task else None

    def text_names(self, keyword: str, block_start: str | None = None) -> list[str]:
        """Names declared with ``keyword`` in the current text (in the current task when
        ``block_start`` is a task's name)."""
        text = self.doc.text
        if block_start is not None:
            m = re.search(rf"(?m)^\s*task\s+{re.escape(block_start)}\b", text)
            if m is None:
                return []
            end = re.search(r"(?m)^task\s", text[m.end():])
            text = text[m.start(): m.end() + end.start() if end else len(text)]
        return re.findall(rf"(?m)^\s*{keyword}\s+([A-Za-z_]\w*)", text)

    def kinds(self) -> list[tuple[str, str]]:
        names = list(self.spec.kinds) if self.spec is not None else []
        return [(n, "kind") for n in dict.fromkeys([*names, *self.text_names("kind")])]

    def functions(self, only: str | None = None) -> list[tuple[str, str]]:
        out = {}
        if self.spec is not None:
            out = {f.name: f.category for f in self.spec.functions.values()}
        for category in ("component", "gate", "def"):
            for name in self.text_names(category):
                out.setdefault(name, category)
        return [(n, c) for n, c in out.items() if only is None or c == only]

    def task_names(self, what: str) -> list[tuple[str, str]]:
        """The current task's entities (with instances), classes, stages or failures."""
        task = self.spec_task()
        out: dict[str, str] = {}
        if task is not None:
            if what == "entity":
                out.update({e.name: "entity" for e in task.entities})
                for c in task.classes:
                    out[c.name] = "class"
                    out.update({i: "entity" for i in c.instances})
            elif what == "stage":
                out.update({s.name: "stage" for s in task.stages})
            elif what == "failure":
                out.update({f.name: "failure" for f in task.failures})
        if self.task:
            keywords = {"entity": ("entity", "class"), "stage": ("stage",),
                        "failure": ("failure",)}[what]
            for keyword in keywords:
                for name in self.text_names(keyword, self.task):
                    out.setdefault(name, keyword)
        return list(out.items())

    def roles(self) -> list[tuple[str, str]]:
        task = self.spec_task()
        failure = task.failure(self.failure) if task is not None and self.failure else None
        names = [r.name for r in failure.roles] if failure is not None else []
        if self.failure:
            m = list(re.finditer(rf"(?m)^\s*failure\s+{re.escape(self.failure)}\b", self.before))
            if m:
                names += re.findall(r"(?m)^\s*role\s+([A-Za-z_]\w*)", self.before[m[-1].start():])
        return [(n, "role") for n in dict.fromkeys(names)]

    def params(self) -> list[tuple[str, str]]:
        m = re.match(r"\s*(?:component|gate|def)\s+\w+\s*\(([^)]*)", self.statement)
        if m is None:
            return []
        return [(p.split(":")[0].strip(), "param") for p in m.group(1).split(",") if ":" in p]

    # ---- what the statement expects -------------------------------------------------------

    def items(self) -> list[dict]:
        stmt = self.statement
        words = _WORD.findall(stmt)
        first = words[0] if words else ""
        typing_first = re.fullmatch(r"\s*\w*", stmt) is not None
        if typing_first and not self.continues:
            return self.keywords()
        after_dot = re.search(r"([A-Za-z_]\w*|\))\s*\.\s*\w*$", stmt)
        if after_dot:
            return self.members(after_dot.group(1))
        names = self.expected(first, stmt)
        return [self.item(name, kind) for name, kind in dict.fromkeys(names)]

    def keywords(self) -> list[dict]:
        words = list(BLOCK_KEYWORDS.get(self.block, ()))
        if self.block == "top" and self.statement.strip() and self.continues:
            words = []
        return [self.item(w, "keyword") for w in words]

    def expected(self, first: str, stmt: str) -> list[tuple[str, str]]:
        last = _WORD.findall(stmt)[-2:] if not re.search(r"\w$", stmt) else \
            _WORD.findall(stmt)[-3:-1]
        previous = last[-1] if last else ""
        if first in ("component", "gate", "def") and self.block == "top":
            if re.search(r"=", stmt.split(")", 1)[-1]) and ")" in stmt:
                return self.expression(self.params())
            if "->" in stmt:
                return [("number", "type"), ("bool", "type"), ("vector", "type")]
            return self.kinds() if re.search(r"[:|]\s*\w*$", stmt) else []
        if first in ("components",):
            return self.functions("component")
        if first == "mask":
            task = self.spec_task()
            listed = [c.name for c in task.components] if task is not None else []
            return [(n, "component") for n in listed] or self.functions("component")
        if first in ("stages", "off"):
            return self.task_names("stage")
        if first == "complete" and self.block == "failure":
            if " when " in stmt:
                return self.expression([*self.roles(), *self.task_names("entity")])
            return self.task_names("stage")
        if first == "gate" and self.block == "bind":
            if ":" in stmt:  # a gate rule sees the roles its bind passes, and the task's entities
                return self.expression([*((a, "role") for a in self.bound),
                                        *self.task_names("entity")])
            return [*self.task_names("stage"), ("*", "stage")]
        if first == "bind":
            if "(" in stmt:
                return self.roles() if self.block == "failure" else self.task_names("entity")
            return self.functions("component")
        if first == "role":
            if re.search(r"\b(where|choose)\b", stmt):
                return self.expression([*self.roles(), *self.task_names("entity")])
            if previous == "from":
                return self.labels()
            return self.kinds() if re.search(r"[:|]", stmt) else []
        if first in ("entity", "class"):
            return self.kinds() if ":" in stmt else []
        if first == "goal":
            return self.task_names("entity")
        if first == "success":
            return self.expression(self.task_names("entity"))
        if first == "credit":
            if " when " in stmt:
                return self.expression(self.task_names("entity"))
            return [(n, k) for n, k in self.task_names("entity") if k == "class"] \
                if previous == "per" else []
        if first == "regularize":
            return [(r, "regularizer") for r in (*REGULARIZERS, *ir.REGULARIZATION_PRESETS)]
        if first == "failure":
            return self.other_failures()
        return []

    def expression(self, names: list[tuple[str, str]]) -> list[tuple[str, str]]:
        if re.search(r"\b(all|any|count|sum)\s*\(\s*\w+\s+in\s+\w*$", self.statement):
            return [(n, k) for n, k in self.task_names("entity") if k == "class"]
        words = [(w, "keyword") for w in EXPRESSION_WORDS]
        builtins = [(b, "builtin") for b in BUILTINS]
        return [*names, *self.functions(), *builtins, *words]

    def labels(self) -> list[tuple[str, str]]:
        task = self.spec_task()
        out = [(n, k) for n, k in self.task_names("entity")]
        if task is not None:
            for e in (*task.entities, *task.classes):
                out += [(_as_label(a), "entity") for a in e.aliases if _as_label(a)]
        return out

    def members(self, target: str) -> list[dict]:
        if target == ")":
            return [self.item(m, "attribute") for m in ("x", "y", "z")]
        kinds = self.kinds_of(target)
        attrs: dict[str, str] = {}
        if self.spec is not None:
            for kind in self.spec.kinds.values():
                if not kinds or kind.name in kinds:
                    attrs.update({a.name: kind.name for a in kind.attrs})
        return [self.item(a, "attribute", f"attribute of kind {k}") for a, k in attrs.items()]

    def kinds_of(self, name: str) -> set[str]:
        for sym in self.index.named(name, ("param", "role", "entity", "class")):
            m = re.search(r":\s*([\w |]+)", sym.detail)
            if m:
                return {k.strip() for k in m.group(1).split("|") if k.strip()}
        return set()

    def other_failures(self) -> list[tuple[str, str]]:
        have = {n for n, _ in self.task_names("failure")}
        found: list[str] = []
        if self.spec is not None:
            found += [f.name for t in self.spec.tasks.values() for f in t.failures]
        try:
            for path in sorted(shipped_specs_dir().glob("*.reco"))[:32]:
                found += re.findall(r"(?m)^\s*failure\s+([A-Za-z_]\w*)",
                                    safeio.read_bytes(path, limit=MAX_SOURCE_BYTES, what="spec")
                                    .decode("utf-8", errors="replace"))
        except safeio.FileReadError:
            pass
        return [(n, "failure") for n in dict.fromkeys(found) if n not in have]

    def item(self, label: str, kind: str, detail: str | None = None) -> dict:
        out: dict = {"label": label, "kind": ITEM_KIND.get(kind, 1)}
        sym = next(iter(self.index.named(label)), None) if kind not in ("keyword", "type") \
            else None
        if detail is None and sym is not None:
            detail = sym.detail
        elif detail is None and kind == "builtin":
            b = BUILTINS[label]
            detail = f"builtin {b.name}({', '.join(b.slots)})" + (f": {b.doc}" if b.doc else "")
        if detail is None:
            detail = kind
        out["detail"] = detail
        return out


def _block_of(head: str) -> str:
    word = (_WORD.findall(head) or ["top"])[0]
    return word if word in BLOCK_KEYWORDS else ("bind" if word == "bind" else "top")


def _named(heads: list[str], keyword: str) -> str | None:
    for head in reversed(heads):
        m = re.match(rf"{keyword}\s+([A-Za-z_]\w*)", head)
        if m:
            return m.group(1)
    return None


def _statement(lines: list[str], block_line: int, block: str) -> tuple[str, bool]:
    """The statement the cursor is in, from its keyword up to the cursor, and whether the
    cursor's line continues it (rather than starting a statement of its own)."""
    keywords = set(BLOCK_KEYWORDS.get(block, ())) | set(BLOCK_KEYWORDS["top"])
    current = lines[-1].rsplit("{", 1)[-1] if "{" in lines[-1] else lines[-1]
    words = _WORD.findall(current)
    if words and words[0] in keywords and len(lines) - 1 >= block_line - 1:
        return current, False
    for i in range(len(lines) - 2, block_line - 2, -1):
        text = lines[i].split("#")[0]
        if i == block_line - 1:
            text = text.rsplit("{", 1)[-1]
        found = _WORD.findall(text)
        if not found or found[0] not in keywords:
            continue
        previous = next((ln.split("#")[0] for ln in reversed(lines[i:-1]) if ln.strip()), "")
        continues = bool(_CONTINUES.search(previous)) or not re.fullmatch(r"\s*\w*", current)
        if not continues:
            return current, False
        joined = " ".join([text.strip(), *(ln.split("#")[0].strip() for ln in lines[i + 1:-1])])
        return f"{joined} {current.strip()}", True
    return current, False


def _as_label(alias: str) -> str:
    return alias if re.fullmatch(r"[A-Za-z_]\w*", alias) else ""


def _files(doc: Document, search_path: Sequence[Path]) -> list[dict]:
    out: dict[str, str] = {}
    for folder in (doc.path.parent, *search_path, shipped_specs_dir()):
        try:
            for p in sorted(Path(folder).glob("*.reco"))[:64]:
                if p.resolve() != doc.path.resolve():
                    out.setdefault(p.name, str(p))
        except OSError:
            continue
    return [{"label": name, "kind": ITEM_KIND["file"], "detail": where}
            for name, where in out.items()]
