"""Every ctypes prototype of the binding against the C headers: names, argument and return types.

The headers are parsed for their XSQ_API declarations and callback typedefs; each C type maps to
the one ctypes type the binding must use, so a declaration cannot drift from the header (a 64-bit
seed declared as 32 bits, a pointer given as an integer, a missing argument).
"""

import ctypes
import os
import re
from ctypes import (POINTER, c_char_p, c_double, c_int, c_int32, c_int64, c_size_t, c_uint32,
                    c_uint64, c_void_p)

import pytest

from xsq import _lib

HERE = os.path.dirname(os.path.abspath(__file__))
INCLUDE = os.environ.get("XSQ_INCLUDE_DIR",
                         os.path.join(HERE, "..", "..", "capi", "include"))

# Functions of the headers the binding deliberately does not declare, with the reason.
UNBOUND = {
    "xsq_similarity_check": "the binding checks plugins through xsq_similarity_check_env",
}

SCALARS = {
    "int32_t": c_int32, "int64_t": c_int64, "uint64_t": c_uint64, "uint32_t": c_uint32,
    "double": c_double, "size_t": c_size_t, "int": c_int, "xsq_status": c_int,
}
HANDLES = {"xsq_config", "xsq_env", "xsq_agent", "xsq_registry", "xsq_similarity", "xsq_env_spec"}
CALLBACKS = {"xsq_eval_fn": _lib.EVAL_FN, "xsq_env_reset_fn": _lib.RESET_FN,
             "xsq_env_step_fn": _lib.STEP_FN, "xsq_env_step_flags_fn": _lib.STEP_FLAGS_FN,
             "xsq_similarity_evaluate_fn": _lib.SIM_EVALUATE_FN,
             "xsq_similarity_radius_fn": _lib.SIM_RADIUS_FN,
             "xsq_user_destroy_fn": _lib.USER_DESTROY_FN, "xsq_progress_fn": _lib.PROGRESS_FN}


def headers_text():
    text = ""
    folder = os.path.join(INCLUDE, "xsq")
    for name in sorted(os.listdir(folder)):
        if name.endswith(".h"):
            with open(os.path.join(folder, name), encoding="utf-8") as f:
                text += f.read() + "\n"
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def ctype_of(decl, is_return=False):
    """The ctypes type for a C type (a parameter's name, if any, is dropped)."""
    t = re.sub(r"\bconst\b", " ", decl).replace("*", " * ")
    words = t.split()
    stars = words.count("*")
    words = [w for w in words if w != "*"]
    if len(words) == 2:  # type and parameter name
        words = words[:1]
    assert len(words) == 1, "cannot read C type %r" % decl
    base = words[0]
    if base == "void":
        if stars == 0:
            assert is_return, "void parameter in %r" % decl
            return None
        return c_void_p if stars == 1 else POINTER(c_void_p)
    if base == "char":
        return c_char_p if stars == 1 else POINTER(c_char_p)
    if base in HANDLES:
        assert stars >= 1, decl
        return c_void_p if stars == 1 else POINTER(c_void_p)
    if base == "xsq_pair":
        return POINTER(_lib.Pair)
    if base == "xsq_similarity_structure":
        return POINTER(_lib.SimilarityStructure)
    if base in CALLBACKS:
        assert stars == 0, decl
        return CALLBACKS[base]
    scalar = SCALARS[base]
    for _ in range(stars):
        scalar = POINTER(scalar)
    return scalar


def split_params(params):
    params = params.strip()
    if params in ("", "void"):
        return []
    return [p.strip() for p in params.split(",")]


def declarations():
    found = {}
    for m in re.finditer(r"XSQ_API\s+([^;(]*?)\b(xsq_\w+)\s*\(([^)]*)\)\s*;", headers_text()):
        found[m.group(2)] = (m.group(1).strip(), split_params(m.group(3)))
    return found


def typedefs():
    found = {}
    for m in re.finditer(r"typedef\s+([^;(]*?)\(\s*\*\s*(xsq_\w+_fn)\s*\)\s*\(([^)]*)\)\s*;",
                         headers_text()):
        found[m.group(2)] = (m.group(1).strip(), split_params(m.group(3)))
    return found


def same(a, b):
    return a is b or (a is not None and b is not None and ctypes.sizeof(a) == ctypes.sizeof(b)
                      and a.__name__ == b.__name__)


def describe(t):
    return "None" if t is None else t.__name__


def test_headers_are_found_and_parsed():
    decls = declarations()
    assert len(decls) >= 60, "only %d XSQ_API declarations found under %s" % (len(decls), INCLUDE)
    assert "xsq_env_seed" in decls and "xsq_agent_update" in decls


@pytest.mark.parametrize("name", sorted(_lib._PROTOTYPES))
def test_prototype_matches_the_header(name):
    decls = declarations()
    assert name in decls, "%s is declared in the binding but not in the headers" % name
    c_ret, c_params = decls[name]
    restype, argtypes = _lib._PROTOTYPES[name]
    want_ret = ctype_of(c_ret, is_return=True)
    assert same(restype, want_ret), "%s returns %s in C, %s in the binding" % (
        name, c_ret, describe(restype))
    assert len(argtypes) == len(c_params), "%s takes %d arguments in C, %d in the binding" % (
        name, len(c_params), len(argtypes))
    for i, (c_param, got) in enumerate(zip(c_params, argtypes)):
        want = ctype_of(c_param)
        assert same(got, want), "%s argument %d (%s): the binding has %s, the header needs %s" % (
            name, i + 1, c_param, describe(got), describe(want))


def test_every_header_function_is_bound_or_listed():
    missing = sorted(set(declarations()) - set(_lib._PROTOTYPES) - set(UNBOUND))
    assert not missing, "functions of the headers the binding does not declare: %s" % missing
    stale = sorted(set(UNBOUND) - set(declarations()))
    assert not stale, "UNBOUND lists functions the headers no longer have: %s" % stale


@pytest.mark.parametrize("name", sorted(CALLBACKS))
def test_callback_types_match_the_typedefs(name):
    c_ret, c_params = typedefs()[name]
    fn = CALLBACKS[name]
    assert same(fn._restype_, ctype_of(c_ret, is_return=True)), name
    assert len(fn._argtypes_) == len(c_params), name
    for c_param, got in zip(c_params, fn._argtypes_):
        assert same(got, ctype_of(c_param)), "%s: %s is %s in the binding" % (
            name, c_param, describe(got))


def test_the_checker_catches_a_narrowed_seed():
    # The check itself can fail: xsq_env_seed declared with a 32-bit seed is refused.
    c_ret, c_params = declarations()["xsq_env_seed"]
    assert not same(c_uint32, ctype_of(c_params[1]))
    assert same(c_uint64, ctype_of(c_params[1]))
