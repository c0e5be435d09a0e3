"""Cython emitter: the ``.pxd`` declaring the C kernels and the thin ``.pyx`` wrappers.

Each wrapper validates its arguments once (``kr16_models._checks``), allocates full float64
outputs (or, for a kernel with one output, writes into a checked ``out=``), calls the single-state kernel directly or the batch kernel with the GIL released, and
returns arrays of shape ``shape`` (one state) or ``(N,) + shape`` (a batch). The class
``Bound`` holds the robot's shared inputs and has the general one-output kernels as methods.
"""

from __future__ import annotations

import json
import math

from kr16_models.naming import batch_capsule_name, capsule_name

from .emit_c import c_name, return_type

_DIRECTIVES = ("# cython: language_level=3, boundscheck=False, wraparound=False, "
               "initializedcheck=False, cdivision=True")


def python_string_body(text: str) -> str:
    """``text`` as the inside of a double-quoted (or triple-double-quoted) Python string literal
    of plain ASCII: printable ASCII as it is, a backslash and a double quote escaped, anything
    else (newlines, non-ASCII) as a \\x, \\u or \\U escape. Evaluating the literal gives
    ``text`` back exactly, and no character of ``text`` can end the literal."""
    out = []
    for char in text:
        code = ord(char)
        if char in '\\"':
            out.append("\\" + char)
        elif 0x20 <= code < 0x7F:
            out.append(char)
        elif code < 0x100:
            out.append(f"\\x{code:02x}")
        elif code < 0x10000:
            out.append(f"\\u{code:04x}")
        else:
            out.append(f"\\U{code:08x}")
    return "".join(out)


def _c_arguments(kernel, typed: bool) -> str:
    args = [("const double *" if typed else "") + a.name for a in kernel.inputs]
    args += [("double *" if typed else "") + a.name for a in kernel.outputs]
    return ", ".join(args)


def pxd(robot: str, codes, banner: str) -> tuple:
    lines = [banner, f'cdef extern from "{robot}.h" nogil:']
    for code in codes:
        kernel = code.kernel
        lines.append(f"    {return_type(kernel)} {c_name(robot, kernel.name)}"
                     f"({_c_arguments(kernel, True)})")
        lines.append(f"    void {c_name(robot, kernel.name)}_batch(size_t count, "
                     f"{_c_arguments(kernel, True)})")
    return f"_{robot}_kernels.pxd", "\n".join(lines) + "\n"


#: The ``out`` argument of a wrapper with one output, in numpydoc layout.
_OUT_DOC = ("    out : ndarray, optional",
            "        Float64, C-contiguous, writeable, of the result's shape and sharing no memory "
            "with an",
            "        input: the result is written into it and it is returned.")


def _sentence(text: str) -> str:
    """An argument's description as a numpydoc sentence: capitalised, with a full stop."""
    text = text.strip()
    return text[:1].upper() + text[1:] + ("" if text.endswith(".") else ".")


def _docstring(kernel, doc: list, arguments, trailing: int, note: str = "") -> list:
    """The numpydoc docstring of a wrapper: summary, Parameters, Returns, Notes."""
    lines = [f'    """{doc[0]}']
    body = doc[1:] + ([note] if note else [])
    if body and body[0].strip():
        lines.append("")  # numpydoc: the summary is the first paragraph
    lines += [f"    {line}".rstrip() for line in body]
    lines += ["", "    Parameters", "    ----------"]
    for k, a in enumerate(arguments):
        kind = (f"array_like, shape ({a.size},) or (N, {a.size})" if a.batched
                else f"array_like, {a.size} numbers")
        lines += [f"    {a.name} : {kind}{', optional' if k >= trailing else ''}",
                  f"        {_sentence(a.doc)}"]
    if len(kernel.outputs) == 1:
        lines += list(_OUT_DOC)
    lines += ["", "    Returns", "    -------"]
    for a in kernel.outputs:
        shape = ", ".join(str(s) for s in a.shape)
        lines += [f"    {a.name} : ndarray, shape ({shape}) or (N, {shape})",
                  f"        {_sentence(a.doc)}"]
    lines += ["", "    Notes", "    -----",
              "    Inputs are read as float64 (lists and other dtypes are converted). A batch of N",
              "    states stacks them along a first axis and returns one result per state; the",
              "    GIL is released while the batch runs.", '    """']
    return lines


def _left_out(code, emitted: dict):
    """The emitted code a call of ``code`` runs when its optional per-state input is left out
    (``Kernel.left_out``), or None where that kernel was not emitted. It must read a subset of
    ``code``'s inputs, the optional one aside, and write the same outputs."""
    kernel = code.kernel
    other = emitted.get(kernel.left_out) if kernel.left_out else None
    if other is None:
        return None
    optional = {a.name for a in kernel.inputs if a.optional and a.batched}
    own = {a.name: a.size for a in kernel.inputs if a.name not in optional}
    if (len(optional) != 1 or bool(other.kernel.failure_error) != bool(kernel.failure_error)
            or any(own.get(a.name) != a.size for a in other.kernel.inputs)
            or [(a.name, a.shape) for a in other.kernel.outputs]
            != [(a.name, a.shape) for a in kernel.outputs]):
        raise ValueError(f"kernel {kernel.name}: {kernel.left_out} must read a subset of its "
                         "inputs without its one optional input, write its outputs and fail "
                         "where it can fail")
    return other


def left_out_targets(codes) -> set:
    """Names of the emitted kernels that another emitted kernel runs when its optional input
    is left out (``Kernel.left_out``): their checks and calls are one ``cdef`` function, which
    both wrappers call (:func:`_wrapper`)."""
    names = {code.kernel.name for code in codes}
    return {code.kernel.left_out for code in codes
            if code.kernel.left_out and code.kernel.left_out in names}


def _arguments(kernel, bound: bool) -> list:
    """The inputs a wrapper of ``kernel`` takes as arguments: all of them, or with ``bound``
    the per-state ones (``Bound`` holds the others)."""
    return [a for a in kernel.inputs if a.batched] if bound else list(kernel.inputs)


def _wrapper(robot: str, code, bound: bool = False, emitted: dict | None = None,
             targets=frozenset()) -> list:
    """The ``def`` of one kernel: module-level (every input an argument), or with ``bound`` a
    method of ``Bound`` (the shared inputs taken from the instance, checked when it was made).
    A kernel with one output takes ``out=`` (keyword only).

    Where ``emitted`` (every code of the module by name) holds the kernel its call without the
    optional input runs (:func:`_left_out`), that call goes straight to that kernel's ``cdef``
    function (module-level: after checking the shared inputs that kernel does not read, as a
    call with the input checks all its arguments), before anything is converted: then it
    costs what a call of that kernel's own wrapper costs (a Bound's rne without f_ext took
    217 ns, against 190 ns for its rne_no_wrench, when it converted and passed everything
    itself). A kernel named in
    ``targets`` (:func:`left_out_targets`) has its checks and calls in a ``cdef`` function,
    ``_<name>``, which its ``def`` calls."""
    kernel = code.kernel
    other = _left_out(code, emitted or {})
    arguments = _arguments(kernel, bound)
    single = len(kernel.outputs) == 1
    doc = kernel.doc.strip().splitlines()
    # Optional inputs at the end of the list may be left out.
    trailing = len(arguments)
    while trailing and arguments[trailing - 1].optional:
        trailing -= 1
    parameters = ["self"] if bound else []
    parameters += [a.name if i < trailing else f"{a.name}=None" for i, a in enumerate(arguments)]
    if single:
        parameters += ["*", "out=None"]
    shared = [a for a in kernel.inputs if not a.batched]
    note = ("With the " + ", ".join(a.name for a in shared) + " bound in this object."
            if bound and shared else "")
    lines = [f"def {kernel.name}({', '.join(parameters)}):"] + \
        _docstring(kernel, doc, arguments, trailing, note)
    required = None
    if other is not None:
        required = next(a.name for a in kernel.inputs if a.optional and a.batched)
        read = {a.name for a in other.kernel.inputs}
        lines.append(f"    if {required} is None:")
        if not bound:
            lines += [f'        as_shared({a.name}, {a.size}, "{a.name}")'
                      for a in shared if a.name not in read]
        lines.append(f"        return {_delegation(other.kernel, bound)}")
    if kernel.name not in targets:
        return lines + _body(robot, code, bound, required)
    lines.append(f"    return {_delegation(kernel, bound)}")
    helper = ["cdef object " + _helper_signature(kernel, bound) + ":"]
    return helper + _body(robot, code, bound, required) + ["", ""] + lines


def _passed(kernel, bound: bool) -> str:
    """What a wrapper passes to ``kernel``'s cdef function: its arguments, and ``out`` for
    one output."""
    names = [a.name for a in _arguments(kernel, bound)]
    if len(kernel.outputs) == 1:
        names.append("out")
    return ", ".join(names)


def _helper_signature(kernel, bound: bool) -> str:
    """``_<name>(...)``: the cdef function of a left-out target, module-level or a ``Bound``
    method, taking what the wrappers pass (:func:`_passed`)."""
    return f"_{kernel.name}({'self, ' if bound else ''}{_passed(kernel, bound)})"


def _delegation(kernel, bound: bool) -> str:
    """The call of ``kernel``'s cdef function (:func:`_helper_signature`) from a wrapper."""
    return f"{'self.' if bound else ''}_{kernel.name}({_passed(kernel, bound)})"


def _body(robot: str, code, bound: bool, required: str | None) -> list:
    """The statements of a wrapper after its signature: the inputs converted and checked, the
    outputs made or ``out`` checked, the kernel called. The optional per-state input named
    ``required`` is known not to be None here (its call without it has gone elsewhere);
    another one left out is read as zeros."""
    kernel = code.kernel
    states = [a for a in kernel.inputs if a.batched]
    shared = [a for a in kernel.inputs if not a.batched]
    single = len(kernel.outputs) == 1
    first = states[0].name
    lines = ["    cdef Py_ssize_t count, other"]
    for a in states:
        target = "count" if a.name == first else "other"
        check = [f'{a.name}_array = as_states({a.name}, {a.size}, "{a.name}", &{target})']
        if a.name != first:
            check.append(f'same_count(other, count, "{a.name}", "{first}")')
        if a.optional and a.name != first and a.name != required:
            lines.append(f"    cdef cnp.ndarray {a.name}_array")
            lines.append(f"    if {a.name} is None:")
            lines.append(f"        {a.name}_array = zero_states(count, {a.size})")
            lines.append("    else:")
            lines += [f"        {line}" for line in check]
        else:
            lines.append(f"    cdef cnp.ndarray {check[0]}")
            lines += [f"    {line}" for line in check[1:]]
    for a in shared:
        value = f"self.{a.name}" if bound else f'as_shared({a.name}, {a.size}, "{a.name}")'
        lines.append(f"    cdef cnp.ndarray {a.name}_array = {value}")
    if single:
        # The arrays out must not overlap: the caller's. A Bound's shared inputs are its own
        # copies, which no caller holds.
        inputs = states if bound else kernel.inputs
        lines.append(f"    cdef PyObject *inputs[{len(inputs)}]")
        lines += [f"    inputs[{i}] = <PyObject *> {a.name}_array" for i, a in enumerate(inputs)]
        names = "".join(f'"{a.name}", ' for a in inputs)
    for a in kernel.outputs:
        dims = ", ".join(["0"] + [str(s) for s in a.shape])
        lines.append(f"    cdef cnp.npy_intp {a.name}_shape[{len(a.shape) + 1}]")
        lines.append(f"    {a.name}_shape[:] = [{dims}]")
        if single:
            lines.append(f"    cdef cnp.ndarray {a.name}_array = output(out, count, {len(a.shape)}, "
                         f"{a.name}_shape, inputs, {len(inputs)}, ({names.rstrip()}))")
        else:
            lines.append(f"    cdef cnp.ndarray {a.name}_array = empty_output(count, "
                         f"{len(a.shape)}, {a.name}_shape)")
    for a in kernel.inputs + kernel.outputs:
        lines.append(f"    cdef double *{a.name}_data = data({a.name}_array)")
    function = c_name(robot, kernel.name)
    arguments = ", ".join(f"{a.name}_data" for a in kernel.inputs + kernel.outputs)
    lines.append("    if count < 0:")
    if kernel.failure_error:
        out = kernel.outputs[0]
        state_names = "".join(f'"{a.name}", ' for a in states)
        arrays = "".join(f"{a.name}_array, " for a in states)
        lines.append(f"        if {function}({arguments}):")
        lines.append(f"            raise ValueError({kernel.failure_error!r})")
        lines.append(f"        if not all_finite({out.name}_data, {out.size}):")
        lines.append(f"            raise overflow_error({kernel.overflow_error!r}, "
                     f"({state_names.rstrip()}), ({arrays.rstrip()}))")
    else:
        lines.append(f"        {function}({arguments})")
    lines.append("    elif count > 0:")
    lines.append("        with nogil:")
    lines.append(f"            {function}_batch(count, {arguments})")
    results = ", ".join(f"{a.name}_array" for a in kernel.outputs)
    lines.append(f"    return {results}")
    return lines


def _bound_class(robot: str, codes) -> list:
    """``Bound``: the general one-output kernels as methods taking only the per-state inputs,
    the shared ones (parameters, gravity, base, tool) copied and checked once when it is made.
    A robot whose constants differ from the description's calls these, compiled, as it calls
    the specialised kernels: no Python function between the caller and the kernel."""
    general = [code for code in codes if len(code.kernel.outputs) == 1
               and not code.kernel.name.endswith("_nominal")]
    emitted = {code.kernel.name: code for code in general}
    sizes = {}
    for code in general:
        for a in code.kernel.inputs:
            if not a.batched:
                if sizes.setdefault(a.name, a.size) != a.size:
                    raise ValueError(f"{a.name}: {sizes[a.name]} numbers in one kernel, "
                                     f"{a.size} in {code.kernel.name}")
    lines = ["@cython.binding(False)", "@cython.final", "cdef class Bound:",
             '    """The general kernels with the shared inputs bound: each method takes the '
             "per-state",
             "    arguments (and ``out=``) of the module-level kernel of its name.", "",
             "    Parameters", "    ----------"]
    lines += [f"    {name} : {size} numbers, copied and checked here" for name, size in sizes.items()]
    lines += ['    """', ""]
    lines += [f"    cdef cnp.ndarray {name}" for name in sizes]
    lines += ["", f"    def __init__(self, {', '.join(sizes)}):"]
    lines += [f'        self.{name} = as_shared({name}, {size}, "{name}").copy()'
              for name, size in sizes.items()]
    lines += ["", "    def __reduce__(self):",
              f"        return Bound, ({''.join(f'self.{name}.copy(), ' for name in sizes)})", ""]
    targets = left_out_targets(general)
    for code in general:
        lines += [f"    {line}" if line else ""
                  for line in _wrapper(robot, code, True, emitted, targets)]
        lines.append("")
    return lines


def _capsule_name(kernel) -> str:
    return capsule_name(kernel.name, [(a.name, a.size) for a in kernel.inputs],
                        [(a.name, math.prod(a.shape)) for a in kernel.outputs],
                        return_type(kernel))


def _batch_capsule_name(kernel) -> str:
    return batch_capsule_name(kernel.name, [(a.name, a.size, a.batched) for a in kernel.inputs],
                              [(a.name, math.prod(a.shape)) for a in kernel.outputs])


def pyx(robot: str, codes, metadata: dict, banner: str) -> tuple:
    kernels = {code.kernel.name: {
        "inputs": [{"name": a.name, "size": a.size, "batched": a.batched} for a in code.kernel.inputs],
        "outputs": [{"name": a.name, "shape": list(a.shape)} for a in code.kernel.outputs],
        "returns": return_type(code.kernel),
    } for code in codes}
    lines = [_DIRECTIVES, banner,
             f'"""Compiled kernels of the {python_string_body(metadata["title"])} (generated; '
             'see METADATA)."""', "",
             "cimport cython", "cimport numpy as cnp", "from cpython.object cimport PyObject",
             "from cpython.pycapsule cimport PyCapsule_New", "",
             "from kr16_models._checks cimport all_finite, as_shared, as_states, data, "
             "empty_output, output, overflow_error, same_count, zero_states",
             f"from _{robot}_kernels cimport *", "", "cnp.import_array()", "",
             "#: What the generator knew about the robot: DH table, limits, speeds, parameters.",
             # The JSON text is ASCII (ensure_ascii); as a JSON string it is also a Python
             # string literal with the same value, since JSON's escapes are Python's.
             f"METADATA = {json.dumps(json.dumps(metadata, sort_keys=True))}",
             "#: Argument layout of every kernel.",
             f"KERNELS = {json.dumps(json.dumps(kernels, sort_keys=True))}",
             "#: The single-state C kernels as function pointers, for C code written against this",
             "#: module (kr16_models._integrate); arguments in the order of KERNELS, the capsule",
             "#: named by the signature (kr16_models.naming.capsule_name).",
             "CAPSULES = {"]
    lines += [f'    "{code.kernel.name}": PyCapsule_New(<void *> {c_name(robot, code.kernel.name)}, '
              f'b"{_capsule_name(code.kernel)}", NULL),' for code in codes]
    lines += ["}",
              "#: The batch C kernels likewise (count states, per-state arguments one after the",
              "#: other; kr16_models.naming.batch_capsule_name), for C code that runs a kernel on",
              "#: many states at once (kr16_models.ikine_select).",
              "BATCH_CAPSULES = {"]
    lines += [f'    "{code.kernel.name}": PyCapsule_New(<void *> '
              f'{c_name(robot, code.kernel.name)}_batch, '
              f'b"{_batch_capsule_name(code.kernel)}", NULL),' for code in codes]
    lines += ["}", "",
              'cdef extern from "kernel_math.h" nogil:', "    int kernel_math_lanes()", "", "",
              "def batch_lanes():",
              '    """States evaluated per vector by the batch kernels here: where the build has '
              "the vector",
              "    path (x86-64 with libmvec), 8 on a CPU with AVX-512, 4 on one with AVX2; "
              "else 1. Set before",
              "    the module is imported, the environment variable KERNEL_MATH_PORTABLE=1 "
              "selects the portable",
              "    path (as without AVX2), KERNEL_MATH_LANES=1 one state at a time with the "
              "vector sin, cos and",
              "    atan2, KERNEL_MATH_LANES=4 four states per vector where the CPU has AVX-512.",
              '    """',
              "    return kernel_math_lanes()", ""]
    emitted = {code.kernel.name: code for code in codes}
    targets = left_out_targets(codes)
    for code in codes:
        lines += [""] + _wrapper(robot, code, False, emitted, targets) + [""]
    lines += [""] + _bound_class(robot, codes)
    return f"_{robot}.pyx", "\n".join(lines)
