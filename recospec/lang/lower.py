"""Syntax tree -> IR: one explicit method per grammar rule, spans copied onto every node.

Lowering is total on any tree the grammar accepts. Problems it can see while building (a
singleton field written twice) become diagnostics beside the module, never exceptions; the
lint rules in ``lint/`` do the rest.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lark import Tree

from recospec.errors import RecoSyntaxError
from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, SourceSpan
from recospec.lang.lower_expr import ExprLowerer, decode_string
from recospec.lang.lower_start import lower_start
from recospec.lang.nesting import syntax_too_deep
from recospec.lang.parser import parse_text


def lower_module(tree: Tree, filename: str) -> tuple[ir.Module, list[Diagnostic]]:
    return _Lowerer(filename).module(tree)


def parse_module(text: str, filename: str = "<string>") -> tuple[ir.Module, list[Diagnostic]]:
    """Parse and lower one source text. Raises :class:`RecoSyntaxError` on bad syntax."""
    tree = parse_text(text, filename)
    try:
        return lower_module(tree, filename)
    except RecursionError:
        line, column = _deepest(tree)
        raise RecoSyntaxError(syntax_too_deep(filename, line, column), text) from None


def _deepest(tree: Tree) -> tuple[int, int]:
    """Where the syntax tree nests deepest (line, column of its first token there): the place
    a "too deep" diagnostic points at. A loop: the tree is too deep for recursion."""
    best, where = -1, (1, 1)
    stack: list[tuple[Any, int]] = [(tree, 0)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, Tree):
            stack.extend((c, level + 1) for c in reversed(node.children))
        elif level > best and getattr(node, "line", None):
            best, where = level, (node.line, node.column)
    return where


MAX_CLASS_INSTANCES = 1000

_SINGLETON_TASK_FIELDS = {
    "instruction": "instruction",
    "components_list": "components",
    "min_confidence": "min_confidence",
    "mask_decl": "mask",
    "success_decl": "success",
    "rubric_decl": "rubric",
}

_SINGLETON_FAILURE_FIELDS = {
    "start_block": "start",
    "description": "description",
    "stages_list": "stages",
    "mask_decl": "mask",
}


class _Lowerer(ExprLowerer):
    """Declarations: modules, kinds, functions, tasks, failures."""

    # ---- module -----------------------------------------------------------------------

    def module(self, tree: Tree) -> tuple[ir.Module, list[Diagnostic]]:
        imports, kinds, functions, tasks = [], [], [], []
        for item in tree.children:
            kind = item.data
            if kind == "import_decl":
                imports.append(
                    ir.ImportDecl(path=decode_string(item.children[0]), span=self.span(item))
                )
            elif kind == "kind_decl":
                kinds.append(self.kind_decl(item))
            elif kind in ("component_decl", "gate_decl", "def_decl"):
                functions.append(self.function_decl(item))
            elif kind == "task_decl":
                tasks.append(self.task_decl(item))
        module = ir.Module(
            path=self.file,
            imports=tuple(imports),
            kinds=tuple(kinds),
            functions=tuple(functions),
            tasks=tuple(tasks),
            span=SourceSpan(file=self.file, line=1, column=1),
        )
        return module, self.diagnostics

    def kind_decl(self, tree: Tree) -> ir.KindDecl:
        name = tree.children[0]
        attrs: list[ir.AttrDecl] = []
        for body in self.subtrees(tree, "kind_body"):
            for attr in self.subtrees(body, "attr_decl"):
                attrs.append(self.attr_decl(attr))
        return ir.KindDecl(name=str(name), attrs=tuple(attrs), span=self.span(tree))

    def attr_decl(self, tree: Tree) -> ir.AttrDecl:
        name = tree.children[0]
        type_name = self.type_name(self.subtrees(tree, "type_name")[0])
        defaults = [c for c in tree.children[1:] if isinstance(c, Tree) and c.data != "type_name"]
        default = self.signed_number(defaults[0]) if defaults else None
        return ir.AttrDecl(name=str(name), type=type_name, default=default, span=self.span(tree))

    @staticmethod
    def type_name(tree: Tree) -> str:
        return str(tree.children[0])

    def signed_number(self, tree: Tree) -> float:
        value = self.number(self.tokens(tree)[-1])
        return -value if tree.data == "neg_number" else value

    def function_decl(self, tree: Tree) -> ir.FunctionDecl:
        category = tree.data.removesuffix("_decl")
        name = tree.children[0]
        params: tuple[ir.Param, ...] = ()
        doc = None
        returns = {"component": "number", "gate": "bool"}.get(category)
        rest = list(tree.children[1:])
        body = rest.pop()
        for child in rest:
            if isinstance(child, Tree) and child.data == "params":
                params = tuple(self.param(p) for p in child.children)
            elif isinstance(child, Tree) and child.data == "doc":
                doc = decode_string(child.children[0])
            elif isinstance(child, Tree) and child.data == "type_name":
                returns = self.type_name(child)
        return ir.FunctionDecl(
            category=category,
            name=str(name),
            params=params,
            returns=returns,
            doc=doc,
            body=self.expr(body),
            span=self.span(tree),
        )

    def param(self, tree: Tree) -> ir.Param:
        name, kind_ref = tree.children
        return ir.Param(name=str(name), kinds=self.kind_ref(kind_ref), span=self.span(tree))

    def kind_ref(self, tree: Tree) -> tuple[ir.Ident, ...]:
        return tuple(self.ident(t) for t in self.tokens(tree))

    # ---- task -------------------------------------------------------------------------

    def task_decl(self, tree: Tree) -> ir.TaskDecl:
        name = tree.children[0]
        fields: dict[str, Any] = {}
        lists: dict[str, list] = {
            "entities": [], "classes": [], "goals": [], "stages": [], "regularization": [],
            "binds": [], "failures": [],
        }
        handlers: dict[str, Callable[[Tree], None]] = {
            "entity_decl": lambda t: lists["entities"].append(self.entity_decl(t)),
            "class_decl": lambda t: lists["classes"].append(self.class_decl(t)),
            "goal_decl": lambda t: lists["goals"].append(self.goal_decl(t)),
            "stage_decl": lambda t: lists["stages"].append(self.stage_decl(t)),
            "regularize_decl": lambda t: lists["regularization"].extend(self.regularize_decl(t)),
            "task_bind": lambda t: lists["binds"].append(self.bind(t.children[0], None, t)),
            "failure_decl": lambda t: lists["failures"].append(self.failure_decl(t)),
        }
        for item in tree.children[1:]:
            if item.data in _SINGLETON_TASK_FIELDS:
                field = _SINGLETON_TASK_FIELDS[item.data]
                if field in fields:
                    self.duplicate(self.keyword(item.data), item, f"task '{name}'")
                    continue
                fields[field] = self.task_singleton(item)
            else:
                handlers[item.data](item)
        return ir.TaskDecl(
            name=str(name),
            **fields,
            **{k: tuple(v) for k, v in lists.items()},
            span=self.span(tree),
        )

    @staticmethod
    def keyword(data: str) -> str:
        return {
            "components_list": "components",
            "mask_decl": "mask",
            "success_decl": "success",
            "rubric_decl": "rubric",
            "stages_list": "stages",
            "start_block": "start",
        }.get(data, data)

    def task_singleton(self, item: Tree) -> Any:
        data = item.data
        if data == "instruction":
            return decode_string(item.children[0])
        if data == "components_list":
            return tuple(self.ident(t) for t in self.tokens(item))
        if data == "min_confidence":
            return self.signed_number(item.children[0])
        if data == "mask_decl":
            return self.mask_decl(item)
        if data == "success_decl":
            return self.expr(item.children[0])
        if data == "rubric_decl":
            return self.rubric_decl(item)
        raise AssertionError(data)  # unreachable: the grammar admits no other singleton

    def entity_body(self, tree: Tree) -> tuple[tuple[str, ...], tuple[ir.AttrValue, ...]]:
        aliases: list[str] = []
        attrs: list[ir.AttrValue] = []
        for body in self.subtrees(tree, "entity_body"):
            for item in body.children:
                if item.data == "aliases":
                    aliases.extend(decode_string(t) for t in item.children)
                else:
                    attrs.append(
                        ir.AttrValue(
                            name=str(item.children[0]),
                            value=self.signed_number(item.children[1]),
                            span=self.span(item),
                        )
                    )
        return tuple(aliases), tuple(attrs)

    def entity_decl(self, tree: Tree) -> ir.EntityDecl:
        name, kind = self.tokens(tree)[:2]
        aliases, attrs = self.entity_body(tree)
        return ir.EntityDecl(
            name=str(name), kind=self.ident(kind), aliases=aliases, attrs=attrs, span=self.span(tree)
        )

    def class_decl(self, tree: Tree) -> ir.ClassDecl:
        name, count, kind = self.tokens(tree)[:3]
        aliases, attrs = self.entity_body(tree)
        size = self.integer(count, f"the instance count of class '{name}'")
        if size is None:
            size = MAX_CLASS_INSTANCES
        elif size > MAX_CLASS_INSTANCES:
            # every instance becomes an entity: refuse before anything expands the class
            self.error("out-of-range", f"expected at most {MAX_CLASS_INSTANCES} instances of "
                       f"class '{name}', found {size}", count,
                       "a scene with that many objects needs another way to name them")
            size = MAX_CLASS_INSTANCES
        return ir.ClassDecl(
            name=str(name),
            count=size,
            kind=self.ident(kind),
            aliases=aliases,
            attrs=attrs,
            span=self.span(tree),
        )

    def goal_decl(self, tree: Tree) -> ir.GoalDecl:
        source, target = self.tokens(tree)
        return ir.GoalDecl(source=self.ident(source), target=self.ident(target), span=self.span(tree))

    def stage_decl(self, tree: Tree) -> ir.StageDecl:
        name = tree.children[0]
        aliases: list[str] = []
        for body in self.subtrees(tree, "stage_body"):
            for al in self.subtrees(body, "aliases"):
                aliases.extend(decode_string(t) for t in al.children)
        return ir.StageDecl(name=str(name), aliases=tuple(aliases), span=self.span(tree))

    def mask_decl(self, tree: Tree) -> ir.Mask:
        entries = []
        for entry in tree.children:
            comp, value = entry.children
            number = self.integer(value, f"the mask entry of '{comp}'")
            entries.append(ir.MaskEntry(component=str(comp), value=0 if number is None else number,
                                        span=self.span(entry)))
        return ir.Mask(entries=tuple(entries), span=self.span(tree))

    def regularize_decl(self, tree: Tree) -> list[ir.RegEntry]:
        return [
            ir.RegEntry(
                name=str(e.children[0]),
                value=self.signed_number(e.children[1]) if e.data == "reg_entry" else None,
                span=self.span(e),
            )
            for e in tree.children
        ]

    def rubric_decl(self, tree: Tree) -> ir.Rubric:
        credits: list[ir.Credit] = []
        complete = None
        for item in tree.children:
            if item.data == "credit":
                weight = self.signed_number(item.children[0])
                per = None
                for sub in self.subtrees(item, "per_clause"):
                    per = self.ident(sub.children[0])
                credits.append(
                    ir.Credit(
                        weight=weight, per=per, when=self.expr(item.children[-1]), span=self.span(item)
                    )
                )
            else:
                if complete is not None:
                    self.duplicate("complete", item, "the rubric")
                    continue
                complete = self.signed_number(item.children[0])
        return ir.Rubric(credits=tuple(credits), complete=complete, span=self.span(tree))

    # ---- failure ----------------------------------------------------------------------

    def failure_decl(self, tree: Tree) -> ir.FailureDecl:
        name = tree.children[0]
        fields: dict[str, Any] = {}
        aliases: list[str] = []
        roles: list[ir.RoleDecl] = []
        binds: list[ir.BindDecl] = []
        completions: list[ir.Completion] = []
        for item in tree.children[1:]:
            data = item.data
            if data in _SINGLETON_FAILURE_FIELDS:
                field = _SINGLETON_FAILURE_FIELDS[data]
                if field in fields:
                    self.duplicate(self.keyword(data), item, f"failure '{name}'")
                    continue
                if data == "description":
                    fields[field] = decode_string(item.children[0])
                elif data == "stages_list":
                    fields[field] = tuple(self.ident(t) for t in self.tokens(item))
                elif data == "start_block":
                    fields[field] = lower_start(self, item, f"the start of failure '{name}'")
                else:
                    fields[field] = self.mask_decl(item)
            elif data == "aliases":
                aliases.extend(decode_string(t) for t in item.children)
            elif data == "role_decl":
                roles.append(self.role_decl(item))
            elif data == "completion":
                stage, expr, *pays = item.children
                amount = self.signed_number(pays[0].children[0]) if pays else 0.0
                completions.append(ir.Completion(stage=self.ident(stage), expr=self.expr(expr),
                                                 pays=amount, span=self.span(item)))
            elif data == "bind_decl":
                body = self.subtrees(item, "bind_body")
                binds.append(self.bind(item.children[0], body[0] if body else None, item))
        return ir.FailureDecl(
            name=str(name),
            aliases=tuple(aliases),
            roles=tuple(roles),
            binds=tuple(binds),
            completions=tuple(completions),
            **fields,
            span=self.span(tree),
        )

    def role_decl(self, tree: Tree) -> ir.RoleDecl:
        name = tree.children[0]
        kinds = self.kind_ref(tree.children[1])
        source = where = choose = choose_by = None
        for clause in tree.children[2:]:
            if clause.data == "from_clause":
                source = self.ident(clause.children[0])
            elif clause.data == "where_clause":
                where = self.expr(clause.children[0])
            elif clause.data == "choose_clause":
                choose = str(clause.children[0].children[0])
                choose_by = self.expr(clause.children[1])
        return ir.RoleDecl(
            name=str(name),
            kinds=kinds,
            source=source,
            where=where,
            choose=choose,
            choose_by=choose_by,
            span=self.span(tree),
        )

    def bind(self, head: Tree, body: Tree | None, whole: Tree) -> ir.BindDecl:
        comp = head.children[0]
        args: tuple[ir.Ident, ...] = ()
        for names in self.subtrees(head, "name_list"):
            args = tuple(self.ident(t) for t in names.children)
        gates: list[ir.GateRule] = []
        off: list[ir.Ident] = []
        if body is not None:
            for rule in body.children:
                if rule.data == "off_rule":
                    off.extend(self.ident(t) for t in rule.children)
                    continue
                stages_tree, expr = rule.children
                stages = None
                if stages_tree.data == "stage_names":
                    stages = tuple(self.ident(t) for t in stages_tree.children)
                gates.append(ir.GateRule(stages=stages, expr=self.expr(expr), span=self.span(rule)))
        return ir.BindDecl(
            component=self.ident(comp), args=args, gates=tuple(gates), off=tuple(off),
            span=self.span(whole),
        )
