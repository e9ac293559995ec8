"""JAX functions as ONNX graphs: the jaxpr of a traced function, one ONNX node per equation.

:func:`convert` traces ``fn`` with a symbolic batch dimension N (``jax.make_jaxpr``
over ``jax.export`` shapes) and writes each equation as the ONNX operator that
computes the same thing; closed-over arrays become initializers. So an exported
graph comes *from* the code the training runs, not from a re-implementation of it.

Why not the ``jax2onnx`` package: 0.17.1 requires ``orbax-checkpoint<0.11.37``,
while flax 0.12.8 (ours) runs with the locked 0.12.8, and it brings equinox,
dm-pix, huggingface-hub and netron along. The functions Anima exports use a few
dozen primitives; this converter covers exactly those (the table ``_RULES``) and
refuses any other by name, so a label written with a primitive it lacks fails at
export time, never silently.

What it does beyond one node per equation:

- constant folding: an equation whose inputs are all known (closed-over arrays,
  literals, index arithmetic on them) is evaluated by JAX at conversion time, so
  gathers see constant indices;
- the batch dimension: a shape holding N (a reshape, a broadcast) reads N from the
  first input that has it, at run time;
- dead nodes (values no output needs) are left out.

Gathers are the single-axis ones indexing with a constant array makes
(``x[:, ids]``); any other gather is refused.
"""

from __future__ import annotations

from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax import export as jax_export
from jax.extend import core as jcore

OPSET = 17
IR_VERSION = 8  # readable by every onnxruntime since 1.10
BATCH = "N"     # the symbolic batch dimension's name, in shapes given and in the graph


class Unsupported(ValueError):
    """The function uses something the converter does not write (a primitive, a gather)."""


class Graph:
    """The nodes and initializers of an ONNX graph being built; every value is named
    by the node or constant that makes it."""

    def __init__(self):
        self.initializers, self.nodes = [], []
        self._count = 0

    def fresh(self, prefix: str) -> str:
        """A name not used yet in this graph."""
        self._count += 1
        return f"{prefix}_{self._count}"

    def const(self, name: str, value) -> str:
        from onnx import numpy_helper

        self.initializers.append(numpy_helper.from_array(np.asarray(value), name))
        return name

    def node(self, op: str, inputs: list[str], output: str, **attrs) -> str:
        from onnx import helper

        self.nodes.append(helper.make_node(op, inputs, [output], name=output, **attrs))
        return output


def _onnx_type(dtype) -> int:
    from onnx import helper

    return helper.np_dtype_to_tensor_dtype(np.dtype(dtype))


class _Converter:
    """Walks a jaxpr, writing nodes into ``g``. A value is a numpy array (known at
    conversion time) or the name of a graph tensor."""

    def __init__(self, g: Graph, batch_dim, batch_source: tuple[str, int]):
        self.g = g
        self.batch_dim = batch_dim        # the symbolic N of the traced shapes
        self.batch_source = batch_source  # (input name, axis) to read N from at run time
        self._n = None

    # -- values ---------------------------------------------------------------

    def tensor(self, value, aval) -> str:
        """``value`` as a graph tensor name (a constant becomes an initializer)."""
        if isinstance(value, str):
            return value
        return self.g.const(self.g.fresh("const"), np.asarray(value, aval.dtype))

    def ints(self, values) -> str:
        return self.g.const(self.g.fresh("ints"), np.asarray(values, np.int64))

    def batch(self) -> str:
        """int64 [1]: N at run time."""
        if self._n is None:
            name, axis = self.batch_source
            self._n = self.g.node("Shape", [name], self.g.fresh("batch"), start=axis, end=axis + 1)
        return self._n

    def shape(self, dims) -> str:
        """int64 [rank]: a shape with N in it, as a tensor."""
        if all(isinstance(d, int) for d in dims):
            return self.ints(list(dims))
        parts = [self.batch() if self.is_batch(d) else self.ints([d]) for d in dims]
        return self.g.node("Concat", parts, self.g.fresh("shape"), axis=0)

    def is_batch(self, d) -> bool:
        if isinstance(d, int):
            return False
        if d == self.batch_dim:
            return True
        raise Unsupported(f"a dimension {d} (only N itself may be symbolic)")

    def node(self, op: str, inputs: list[str], **attrs) -> str:
        return self.g.node(op, inputs, self.g.fresh(op.lower()), **attrs)

    # -- the walk -------------------------------------------------------------

    def run(self, jaxpr, consts, args) -> list:
        env = {}

        def read(v):
            return np.asarray(v.val) if isinstance(v, jcore.Literal) else env[v]

        for var, value in zip(jaxpr.constvars, consts):
            env[var] = np.asarray(value)
        for var, value in zip(jaxpr.invars, args):
            env[var] = value
        for eqn in jaxpr.eqns:
            ins = [read(v) for v in eqn.invars]
            outs = self.equation(eqn, ins)
            for var, value in zip(eqn.outvars, outs):
                env[var] = value
        return [read(v) for v in jaxpr.outvars]

    def equation(self, eqn, ins) -> list:
        name = eqn.primitive.name
        if all(isinstance(v, np.ndarray) for v in ins) and not any(
                _symbolic(v.aval) for v in eqn.outvars):
            return _folded(eqn, ins)
        if name in _INLINED:
            sub = _sub_jaxpr(eqn)
            return self.run(sub.jaxpr, sub.consts, ins)
        rule = _RULES.get(name)
        if rule is None:
            raise Unsupported(f"primitive {name!r} has no ONNX rule (anima.jaxpr_onnx)")
        avals = [v.aval for v in eqn.invars]
        tensors = [self.tensor(v, a) for v, a in zip(ins, avals)]
        out = rule(self, eqn, tensors, ins)
        return out if isinstance(out, list) else [out]


def _same(a, b) -> bool:
    """Two dimensions are equal (ints, or the same symbolic expression)."""
    if isinstance(a, int) != isinstance(b, int):
        return False
    return a == b


def _symbolic(aval) -> bool:
    return any(not isinstance(d, int) for d in getattr(aval, "shape", ()))


def _folded(eqn, ins) -> list[np.ndarray]:
    """The equation evaluated by JAX now, on known inputs."""
    outs = eqn.primitive.bind(*[jnp.asarray(v) for v in ins], **eqn.params)
    outs = outs if eqn.primitive.multiple_results else [outs]
    return [np.asarray(o) for o in outs]


_INLINED = ("jit", "closed_call", "custom_jvp_call", "custom_vjp_call", "checkpoint")


def _sub_jaxpr(eqn):
    for key in ("jaxpr", "call_jaxpr", "fun_jaxpr"):
        sub = eqn.params.get(key)
        if sub is not None:
            return sub if isinstance(sub, jcore.ClosedJaxpr) else jcore.ClosedJaxpr(sub, ())
    raise Unsupported(f"primitive {eqn.primitive.name!r}: no inner jaxpr found")


# -- rules: (converter, eqn, input tensor names, input values) -> output name(s) ----

def _elementwise(op: str) -> Callable:
    return lambda c, eqn, x, _: c.node(op, x)


def _not_equal(c, eqn, x, _):
    return c.node("Not", [c.node("Equal", x)])


def _logical(op: str) -> Callable:
    def rule(c, eqn, x, _):
        if any(v.aval.dtype != np.bool_ for v in eqn.invars):
            raise Unsupported(f"primitive {eqn.primitive.name!r} on integers (bitwise)")
        return c.node(op, x)
    return rule


def _rsqrt(c, eqn, x, _):
    return c.node("Reciprocal", [c.node("Sqrt", x)])


def _square(c, eqn, x, _):
    return c.node("Mul", [x[0], x[0]])


def _integer_pow(c, eqn, x, _):
    """x ** y by repeated squaring, in the order XLA multiplies."""
    y = eqn.params["y"]
    if y == 0:
        raise Unsupported("integer_pow with exponent 0")
    base, acc, n = x[0], None, abs(y)
    while n:
        if n & 1:
            acc = base if acc is None else c.node("Mul", [acc, base])
        n >>= 1
        if n:
            base = c.node("Mul", [base, base])
    return c.node("Reciprocal", [acc]) if y < 0 else acc


def _clamp(c, eqn, x, _):
    lo, v, hi = x
    return c.node("Min", [c.node("Max", [v, lo]), hi])


def _select_n(c, eqn, x, _):
    """select_n(p, *cases): cases[p] (False/True picks the first/second of two)."""
    pred, cases = x[0], x[1:]
    if eqn.invars[0].aval.dtype == np.bool_:
        return c.node("Where", [pred, cases[1], cases[0]])
    out = cases[0]
    for k, case in enumerate(cases[1:], start=1):
        k_t = c.tensor(np.asarray(k, eqn.invars[0].aval.dtype), eqn.invars[0].aval)
        out = c.node("Where", [c.node("Equal", [pred, k_t]), case, out])
    return out


def _convert(c, eqn, x, _):
    return c.node("Cast", x, to=_onnx_type(eqn.params["new_dtype"]))


def _reshape(c, eqn, x, _):
    if eqn.params.get("dimensions") is not None:
        raise Unsupported("reshape with dimensions (a transposing reshape)")
    return c.node("Reshape", [x[0], c.shape(eqn.params["new_sizes"])])


def _squeeze(c, eqn, x, _):
    return c.node("Squeeze", [x[0], c.ints(eqn.params["dimensions"])])


def _broadcast_in_dim(c, eqn, x, _):
    shape, dims = eqn.params["shape"], eqn.params["broadcast_dimensions"]
    out = x[0]
    new_axes = [i for i in range(len(shape)) if i not in dims]
    if new_axes:
        out = c.node("Unsqueeze", [out, c.ints(new_axes)])
    in_shape = eqn.invars[0].aval.shape
    ranked = [1] * len(shape)
    for i, d in zip(dims, in_shape):
        ranked[i] = d
    if not all(_same(a, b) for a, b in zip(ranked, shape)):
        out = c.node("Expand", [out, c.shape(shape)])
    return out


def _slice(c, eqn, x, _):
    shape = eqn.invars[0].aval.shape
    starts, limits = eqn.params["start_indices"], eqn.params["limit_indices"]
    strides = eqn.params["strides"] or (1,) * len(shape)
    axes = [i for i in range(len(shape))
            if starts[i] != 0 or strides[i] != 1 or not _same(limits[i], shape[i])]
    if not axes:
        return c.node("Identity", x)
    for i in axes:
        if not isinstance(limits[i], int):
            raise Unsupported("a slice of part of the batch dimension")
    return c.node("Slice", [x[0], c.ints([starts[i] for i in axes]), c.ints([limits[i] for i in axes]),
                            c.ints(axes), c.ints([strides[i] for i in axes])])


def _concatenate(c, eqn, x, _):
    return c.node("Concat", x, axis=eqn.params["dimension"])


def _stack(c, eqn, x, _):
    axis = eqn.params["axis"]
    return c.node("Concat", [c.node("Unsqueeze", [v, c.ints([axis])]) for v in x], axis=axis)


def _split(c, eqn, x, _):
    sizes = list(eqn.params["sizes"])
    outs = [c.g.fresh("split") for _ in sizes]
    from onnx import helper

    c.g.nodes.append(helper.make_node("Split", [x[0], c.ints(sizes)], outs, name=outs[0],
                                      axis=eqn.params["axis"]))
    return outs


def _transpose(c, eqn, x, _):
    return c.node("Transpose", x, perm=list(eqn.params["permutation"]))


def _reduce(op: str, axes_as_input: bool) -> Callable:
    def rule(c, eqn, x, _):
        axes = list(eqn.params["axes"])
        if axes_as_input:
            return c.node(op, [x[0], c.ints(axes)], keepdims=0)
        return c.node(op, x, axes=axes, keepdims=0)
    return rule


def _dot_general(c, eqn, x, _):
    """MatMul for x @ W (contracting x's last axis with a matrix's first), else Einsum."""
    (lc, rc), (lb, rb) = eqn.params["dimension_numbers"]
    lr, rr = len(eqn.invars[0].aval.shape), len(eqn.invars[1].aval.shape)
    if not lb and not rb and tuple(lc) == (lr - 1,) and tuple(rc) == (0,) and rr == 2:
        return c.node("MatMul", x)
    letters = iter("abcdefghijklmnopqrstuvwxyz")
    lhs = [next(letters) for _ in range(lr)]
    rhs = [next(letters) for _ in range(rr)]
    for i, j in zip(lc, rc):
        rhs[j] = lhs[i]
    for i, j in zip(lb, rb):
        rhs[j] = lhs[i]
    batch = [lhs[i] for i in lb]
    free_l = [lhs[i] for i in range(lr) if i not in lc and i not in lb]
    free_r = [rhs[j] for j in range(rr) if j not in rc and j not in rb]
    eq = f"{''.join(lhs)},{''.join(rhs)}->{''.join(batch + free_l + free_r)}"
    return c.node("Einsum", x, equation=eq)


def _gather(c, eqn, x, values):
    """A gather with constant indices: one block (a slice), or the elements ``ids`` along
    one axis."""
    if not isinstance(values[1], np.ndarray) or eqn.params["dimension_numbers"].operand_batching_dims:
        raise Unsupported("a gather with indices known only at run time")
    if values[1].ndim == 1:
        return _gather_block(c, eqn, x, values[1])
    return _gather_take(c, eqn, x, values[1])


def _gather_block(c, eqn, x, start):
    """operand[a:a + size, ...] at one constant start (x[..., :3]): Slice, Squeeze the
    collapsed axes. XLA clamps the start so that the block fits."""
    dn = eqn.params["dimension_numbers"]
    shape, sizes = eqn.invars[0].aval.shape, eqn.params["slice_sizes"]
    axes = list(dn.start_index_map)
    for j in range(len(shape)):
        if j not in axes and not _same(sizes[j], shape[j]):
            raise Unsupported("a gather of part of an axis it has no start index for")
    if any(not isinstance(shape[j], int) for j in axes):
        raise Unsupported("a gather of part of the batch dimension")
    lo = [int(np.clip(s, 0, shape[j] - sizes[j])) for s, j in zip(start, axes)]
    out = c.node("Slice", [x[0], c.ints(lo), c.ints([a + sizes[j] for a, j in zip(lo, axes)]),
                           c.ints(axes)])
    if dn.collapsed_slice_dims:
        out = c.node("Squeeze", [out, c.ints(list(dn.collapsed_slice_dims))])
    return out


def _gather_take(c, eqn, x, indices):
    """operand[..., ids, ...] along one axis: Gather, then the axes put where JAX puts them."""
    dn = eqn.params["dimension_numbers"]
    shape, sizes = eqn.invars[0].aval.shape, eqn.params["slice_sizes"]
    single = len(dn.start_index_map) == 1 and tuple(dn.collapsed_slice_dims) == tuple(dn.start_index_map)
    k = dn.start_index_map[0] if single else None
    if not single or sizes[k] != 1 or not all(
            _same(sizes[j], shape[j]) for j in range(len(shape)) if j != k):
        raise Unsupported("a gather other than a block or x[..., constant indices, ...]")
    ids = indices[..., 0]
    if ids.size and (ids.min() < 0 or ids.max() >= shape[k]):
        raise Unsupported("a gather with indices out of bounds")
    out = c.node("Gather", [x[0], c.ints(ids)], axis=k)
    # ONNX: shape[:k] + ids.shape + shape[k+1:]; JAX: the slice dims at offset_dims,
    # the indices' dims at the other positions, each group in order
    rank = len(shape) - 1 + ids.ndim
    onnx_slice = [a for a in range(rank) if not k <= a < k + ids.ndim]
    onnx_batch = list(range(k, k + ids.ndim))
    offset = list(dn.offset_dims)
    perm, s, b = [], iter(onnx_slice), iter(onnx_batch)
    for p in range(rank):
        perm.append(next(s) if p in offset else next(b))
    return out if perm == list(range(rank)) else c.node("Transpose", [out], perm=perm)


_RULES: dict[str, Callable] = {
    **{p: _elementwise(op) for p, op in {
        "add": "Add", "sub": "Sub", "mul": "Mul", "div": "Div", "max": "Max", "min": "Min",
        "pow": "Pow", "neg": "Neg", "sqrt": "Sqrt", "exp": "Exp", "log": "Log", "tanh": "Tanh",
        "logistic": "Sigmoid", "abs": "Abs", "sign": "Sign", "floor": "Floor", "ceil": "Ceil",
        "sin": "Sin", "cos": "Cos", "gt": "Greater", "lt": "Less", "ge": "GreaterOrEqual",
        "le": "LessOrEqual", "eq": "Equal", "copy": "Identity"}.items()},
    **{p: _logical(op) for p, op in {"and": "And", "or": "Or", "xor": "Xor", "not": "Not"}.items()},
    "ne": _not_equal, "rsqrt": _rsqrt, "square": _square, "integer_pow": _integer_pow,
    "clamp": _clamp, "select_n": _select_n, "convert_element_type": _convert,
    "reshape": _reshape, "squeeze": _squeeze,
    "broadcast_in_dim": _broadcast_in_dim, "slice": _slice, "concatenate": _concatenate,
    "stack": _stack, "split": _split, "transpose": _transpose,
    "reduce_sum": _reduce("ReduceSum", True), "reduce_max": _reduce("ReduceMax", False),
    "reduce_min": _reduce("ReduceMin", False), "dot_general": _dot_general, "gather": _gather,
}


# -- the model ------------------------------------------------------------------

def _live(nodes, outputs: Sequence[str]) -> list:
    """The nodes some output needs, in their order."""
    needed, keep = set(outputs), []
    for node in reversed(nodes):
        if needed & set(node.output):
            keep.append(node)
            needed |= set(node.input)
    return keep[::-1]


def _symbolic_shapes(inputs):
    (n,) = jax_export.symbolic_shape(BATCH)
    shapes = [tuple(n if d == BATCH else d for d in shape) for _, shape, _ in inputs]
    return n, [jax.ShapeDtypeStruct(s, dt) for s, (_, _, dt) in zip(shapes, inputs)]


def convert(fn: Callable, inputs: Sequence[tuple[str, tuple, object]], outputs: Sequence[str],
            name: str, doc: str = "", props: dict[str, str] | None = None):
    """The ONNX ModelProto of ``fn``.

    Args:
      fn: a function of the inputs, in order, returning one array per output.
      inputs: (name, shape, dtype) per argument; a shape may hold "N", the batch
        dimension, the same at every input and output that has it.
      outputs: the names of ``fn``'s results.
      name, doc, props: the graph's name, the model's doc string and metadata.
    Every input stays a graph input, used or not.
    """
    import onnx
    from onnx import helper

    n, specs = _symbolic_shapes(inputs)
    closed = jax.make_jaxpr(fn)(*specs)
    source = next(((nm, list(shape).index(BATCH)) for nm, shape, _ in inputs if BATCH in shape),
                  None)
    g = Graph()
    conv = _Converter(g, n, source)
    results = conv.run(closed.jaxpr, closed.consts, [nm for nm, _, _ in inputs])
    out_avals = [v.aval for v in closed.jaxpr.outvars]
    for out_name, value, aval in zip(outputs, results, out_avals):
        g.node("Identity", [conv.tensor(value, aval)], out_name)
    nodes = _live(g.nodes, outputs)
    used = {i for node in nodes for i in node.input}
    inits = [t for t in g.initializers if t.name in used]

    def info(nm, aval_shape, dtype):
        dims = [BATCH if not isinstance(d, int) else d for d in aval_shape]
        return helper.make_tensor_value_info(nm, _onnx_type(dtype), dims)

    graph = helper.make_graph(
        nodes, name,
        inputs=[info(nm, shape, dt) for nm, shape, dt in inputs],
        outputs=[info(nm, a.shape, a.dtype) for nm, a in zip(outputs, out_avals)],
        initializer=inits)
    model = helper.make_model(graph, producer_name="anima", doc_string=doc,
                              opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = IR_VERSION
    if props:
        helper.set_model_props(model, props)
    onnx.checker.check_model(model, full_check=True)
    return model
