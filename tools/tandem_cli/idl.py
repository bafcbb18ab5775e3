"""The IDL's enums for the Python tools: read from idl/tandem/*.idl by tools/idlgen/idlparse.py,
the parser the C++ enums are generated with (tandem::msg::FailsafeMode and its text names),
so a mode is named the same way in a record, a service's log and a tool."""

import functools
import os
import sys

from .paths import REPO_DIR, TOOLS_DIR

sys.path.insert(0, os.path.join(TOOLS_DIR, "idlgen"))
import idlparse  # noqa: E402  (tools/idlgen, path above)

IDL_DIR = os.path.join(REPO_DIR, "idl", "tandem")


@functools.cache
def enums():
    """{name: idlparse.Enum} of every enum of the repository's IDL."""
    files = sorted(os.path.join(IDL_DIR, n) for n in os.listdir(IDL_DIR) if n.endswith(".idl"))
    return {e.name: e for e in idlparse.parse_enums(files)}


def enum(name):
    """The enum called `name` ("FailsafeMode"); KeyError naming the known ones if none is."""
    known = enums()
    if name not in known:
        raise KeyError(f"no enum {name!r} in {IDL_DIR}: expected one of {', '.join(known)}")
    return known[name]


def value(enum_name, text):
    """The ordinal of one text name ("interactive" of MissionPhase: 2), as a uint8 field
    carries it; KeyError if the enum has no such name."""
    return enum(enum_name).value(text)


def names(enum_name, *texts):
    """A set of the given text names of one enum, each checked against the IDL (KeyError on a
    name it does not have: a tool cannot go on testing for a mode that was renamed)."""
    e = enum(enum_name)
    for text in texts:
        e.value(text)
    return frozenset(texts)
