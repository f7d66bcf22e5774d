"""The typed intermediate representation of `.reco` specs.

Every node is a frozen pydantic model carrying the span it came from, so that checks can point
at source and the compiler can never mutate a spec it was handed. Lowering (``lower.py``) is the
only producer; checks, the formatter, the compiler and the runtime are consumers.
"""

from __future__ import annotations

from functools import cached_property
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from recospec.lang.diagnostics import SourceSpan

ValueType = Literal["number", "bool", "vector"]


class Node(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    span: SourceSpan | None = None


class Ident(Node):
    """A name as written at a use site, kept with its own span for precise diagnostics."""

    name: str


# ---- expressions ----------------------------------------------------------------------------


class Num(Node):
    node: Literal["num"] = "num"
    value: float


class Bool(Node):
    node: Literal["bool"] = "bool"
    value: bool


class Ref(Node):
    """A name: a parameter, a role, a quantifier variable or a task entity."""

    node: Literal["ref"] = "ref"
    name: str


class Vector(Node):
    node: Literal["vector"] = "vector"
    items: tuple[Expr, Expr, Expr]


class Unary(Node):
    node: Literal["unary"] = "unary"
    op: Literal["-", "not"]
    operand: Expr


BinaryOp = Literal["+", "-", "*", "/", "and", "or", "<", "<=", ">", ">=", "==", "!="]


class Binary(Node):
    node: Literal["binary"] = "binary"
    op: BinaryOp
    left: Expr
    right: Expr


class Member(Node):
    """``v.x`` on a vector, or ``e.radius``: a static attribute of an entity."""

    node: Literal["member"] = "member"
    target: Expr
    name: str


class Call(Node):
    """A builtin (``pos``, ``norm``, ``at_trigger`` ...) or a component, gate or def."""

    node: Literal["call"] = "call"
    func: str
    args: tuple[Expr, ...] = ()


class Quantifier(Node):
    """``all(b in broccoli: ...)``: unrolled over a class's instances when a reward is bound."""

    node: Literal["quantifier"] = "quantifier"
    quant: Literal["all", "any", "count", "sum"]
    var: str
    domain: str
    body: Expr


Expr = Annotated[
    Num | Bool | Ref | Vector | Unary | Binary | Member | Call | Quantifier,
    Field(discriminator="node"),
]

# Vector, Unary, Binary, Member, Call and Quantifier name ``Expr`` before it exists; with
# defer_build pydantic resolves it when a model is first validated (the Spec that holds them
# builds them all then), so nothing is rebuilt here at import, where a check's cold start pays.


# ---- top-level declarations -----------------------------------------------------------------


class ImportDecl(Node):
    path: str


class AttrDecl(Node):
    """A static attribute every entity of a kind has, e.g. a receptacle's ``radius``."""

    name: str
    type: ValueType = "number"
    default: float | None = None


class KindDecl(Node):
    name: str
    attrs: tuple[AttrDecl, ...] = ()


class Param(Node):
    name: str
    kinds: tuple[Ident, ...]


class FunctionDecl(Node):
    """A component (number-valued potential), a gate (boolean predicate) or a helper def."""

    category: Literal["component", "gate", "def"]
    name: str
    params: tuple[Param, ...] = ()
    returns: ValueType
    doc: str | None = None
    body: Expr


# ---- tasks ------------------------------------------------------------------------------------


class AttrValue(Node):
    name: str
    value: float


class EntityDecl(Node):
    name: str
    kind: Ident
    aliases: tuple[str, ...] = ()
    attrs: tuple[AttrValue, ...] = ()


class ClassDecl(Node):
    """``class broccoli[3]: object``: instances ``broccoli_1`` .. ``broccoli_3`` share it all."""

    name: str
    kind: Ident
    count: int
    aliases: tuple[str, ...] = ()
    attrs: tuple[AttrValue, ...] = ()

    @property
    def instances(self) -> tuple[str, ...]:
        return tuple(f"{self.name}_{i}" for i in range(1, self.count + 1))


class GoalDecl(Node):
    """``goal broccoli -> middle_red_dish``: where an entity (or each instance of a class) goes."""

    source: Ident
    target: Ident


class StageDecl(Node):
    name: str
    aliases: tuple[str, ...] = ()


class MaskEntry(Node):
    component: str
    value: int


class Mask(Node):
    entries: tuple[MaskEntry, ...]

    @property
    def vector(self) -> tuple[int, ...]:
        return tuple(e.value for e in self.entries)


class RegEntry(Node):
    """``name = value``, or (``value`` None) a named preset of coefficients such as ``paper``."""

    name: str
    value: float | None = None


# Named regularization presets (`regularize paper`). The paper's values: lambda1, lambda2 of
# its Omega, and the action-delta and sign-flip coefficients of its PPO table.
REGULARIZATION_PRESETS: dict[str, dict[str, float]] = {
    "paper": {"lambda1": 0.01, "lambda2": 0.01, "action_delta": 0.005, "sign_flip": 0.01},
}


class Credit(Node):
    weight: float
    per: Ident | None = None
    when: Expr


class Rubric(Node):
    credits: tuple[Credit, ...] = ()
    complete: float | None = None


class RoleDecl(Node):
    """A slot the descriptor's entity pool fills: kind, optional source label, filter, tie-break."""

    name: str
    kinds: tuple[Ident, ...]
    source: Ident | None = None
    where: Expr | None = None
    choose: Literal["lowest", "highest"] | None = None
    choose_by: Expr | None = None


class GateRule(Node):
    """The gate of one component in the listed stages (``stages is None`` means every stage)."""

    stages: tuple[Ident, ...] | None = None
    expr: Expr


class BindDecl(Node):
    component: Ident
    args: tuple[Ident, ...] = ()
    gates: tuple[GateRule, ...] = ()
    off: tuple[Ident, ...] = ()  # stages in which the term is off: it neither pays nor costs


class Completion(Node):
    """When the recovery moves on from ``stage``: the first step this holds (docs/language.md)."""

    stage: Ident
    expr: Expr
    pays: float = 0.0  # what M4 pays the step the stage completes


class StartDecl(Node):
    """How a simulator scene is reset into a failure (docs/language.md, "Start states").

    Data only: the Fetch backend compiles it into an initializer (``fetch/start_states.py``),
    and ``hook`` names an installed entry point, never a module to import from the text.
    """

    entity: Ident | None = None  # an entity or a class (one instance drawn per reset)
    where: Literal["on", "in", "beside", "held"] | None = None
    place: Ident | None = None  # the surface (on) or receptacle (in, beside)
    pose: Literal["upright", "lying"] | None = None
    progress: float | None = None  # each other object already in its goal with this chance
    hook: str | None = None


class FailureDecl(Node):
    name: str
    aliases: tuple[str, ...] = ()
    description: str | None = None
    stages: tuple[Ident, ...] = ()
    completions: tuple[Completion, ...] = ()
    roles: tuple[RoleDecl, ...] = ()
    mask: Mask | None = None
    binds: tuple[BindDecl, ...] = ()
    start: StartDecl | None = None

    def role(self, name: str) -> RoleDecl | None:
        return next((r for r in self.roles if r.name == name), None)

    def bind_for(self, component: str) -> BindDecl | None:
        return next((b for b in self.binds if b.component.name == component), None)

    def completion(self, stage: str) -> Completion | None:
        return next((c for c in self.completions if c.stage.name == stage), None)


class TaskDecl(Node):
    name: str
    instruction: str | None = None
    components: tuple[Ident, ...] = ()
    min_confidence: float | None = None
    entities: tuple[EntityDecl, ...] = ()
    classes: tuple[ClassDecl, ...] = ()
    goals: tuple[GoalDecl, ...] = ()
    stages: tuple[StageDecl, ...] = ()
    mask: Mask | None = None
    regularization: tuple[RegEntry, ...] = ()
    success: Expr | None = None
    rubric: Rubric | None = None
    binds: tuple[BindDecl, ...] = ()
    failures: tuple[FailureDecl, ...] = ()

    @property
    def component_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.components)

    def failure(self, name: str) -> FailureDecl | None:
        return next((f for f in self.failures if f.name == name), None)

    def regularizers(self) -> dict[str, float]:
        """The penalty coefficients: presets expanded in order, later entries overriding."""
        out: dict[str, float] = {}
        for r in self.regularization:
            if r.value is None:
                out.update(REGULARIZATION_PRESETS.get(r.name, {}))
            else:
                out[r.name] = r.value
        return out

    def entity(self, name: str) -> EntityDecl | None:
        return next((e for e in self.entities if e.name == name), None)

    def klass(self, name: str) -> ClassDecl | None:
        return next((c for c in self.classes if c.name == name), None)

    def binds_for(self, component: str) -> tuple[BindDecl, ...]:
        """The task-level binds of a component: several may sum, one term per instance each."""
        return tuple(b for b in self.binds if b.component.name == component)

    def bind_entities(self, bind: BindDecl) -> list[tuple[str, ...]]:
        """The entity tuples a task-level bind stands for: a class argument, each instance."""
        expanded: list[tuple[str, ...]] = [()]
        for arg in bind.args:
            klass = self.klass(arg.name)
            names = klass.instances if klass is not None else (arg.name,)
            expanded = [t + (n,) for t in expanded for n in names]
        return expanded


class Module(Node):
    """One parsed `.reco` file."""

    path: str
    imports: tuple[ImportDecl, ...] = ()
    kinds: tuple[KindDecl, ...] = ()
    functions: tuple[FunctionDecl, ...] = ()
    tasks: tuple[TaskDecl, ...] = ()


class Spec(Node):
    """A root module with everything it imports, in load order (imports first)."""

    root: str
    modules: tuple[Module, ...]

    @cached_property
    def kinds(self) -> dict[str, KindDecl]:
        return {k.name: k for m in self.modules for k in m.kinds}

    @cached_property
    def functions(self) -> dict[str, FunctionDecl]:
        return {f.name: f for m in self.modules for f in m.functions}

    @cached_property
    def tasks(self) -> dict[str, TaskDecl]:
        return {t.name: t for m in self.modules for t in m.tasks}

    def task(self, name: str) -> TaskDecl | None:
        return self.tasks.get(name)


def children(expr: Expr) -> tuple[Expr, ...]:
    """The direct sub-expressions of an expression, in source order."""
    if isinstance(expr, Vector):
        return expr.items
    if isinstance(expr, Unary):
        return (expr.operand,)
    if isinstance(expr, Binary):
        return (expr.left, expr.right)
    if isinstance(expr, Member):
        return (expr.target,)
    if isinstance(expr, Call):
        return expr.args
    if isinstance(expr, Quantifier):
        return (expr.body,)
    return ()


def strip_spans(value: Any, skip: frozenset[str] = frozenset({"span"})) -> Any:
    """The IR as plain data with every span (and field named in ``skip``) removed.

    Equality "spans aside". Iterative, so the deepest expression the parser accepts converts
    without recursion limits.
    """
    root: list[Any] = [None]
    stack: list[tuple[Any, Any, Any]] = [(value, root, 0)]
    while stack:
        item, parent, key = stack.pop()
        if isinstance(item, BaseModel):
            out: dict[str, Any] = {}
            for name in type(item).model_fields:
                if name not in skip:
                    stack.append((getattr(item, name), out, name))
        elif isinstance(item, dict):
            out = {}
            for k, v in item.items():
                if k not in skip:
                    stack.append((v, out, k))
        elif isinstance(item, (list, tuple)):
            out = [None] * len(item)
            for i, v in enumerate(item):
                stack.append((v, out, i))
        else:
            out = item
        parent[key] = out
    return root[0]
