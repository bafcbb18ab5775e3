"""A parser for the small IDL subset Tandem uses (modules, @final structs, @key members,
primitive types, strings, nested structs, fixed-size arrays, enums, #include).

The parsed model is the one description every generator works from: the project's own
message structs (emit_app.py) and each vendor's conversion code (emit_fastdds.py,
emit_cyclonedds.py)."""
from __future__ import annotations

import dataclasses
import os
import re
import sys

PRIMITIVES = {
    # idl type: (C++ type, Cyclone C type, size class)
    "double": ("double", "double"),
    "float": ("float", "float"),
    "boolean": ("bool", "bool"),
    "octet": ("uint8_t", "uint8_t"),
    "char": ("char", "char"),
    "int8": ("int8_t", "int8_t"),
    "uint8": ("uint8_t", "uint8_t"),
    "int16": ("int16_t", "int16_t"),
    "uint16": ("uint16_t", "uint16_t"),
    "int32": ("int32_t", "int32_t"),
    "uint32": ("uint32_t", "uint32_t"),
    "int64": ("int64_t", "int64_t"),
    "uint64": ("uint64_t", "uint64_t"),
    "long": ("int32_t", "int32_t"),
    "string": ("std::string", "char *"),
}


@dataclasses.dataclass
class Field:
    name: str
    idl_type: str           # primitive name or a struct's scoped name ("tandem::Header")
    array: int | None       # fixed array length, or None
    key: bool

    @property
    def is_primitive(self) -> bool:
        return self.idl_type in PRIMITIVES

    @property
    def is_string(self) -> bool:
        return self.idl_type == "string"


@dataclasses.dataclass
class Struct:
    module: list[str]
    name: str
    fields: list[Field]
    final: bool
    source: str

    @property
    def scoped(self) -> str:
        return "::".join(self.module + [self.name])

    @property
    def c_name(self) -> str:
        return "_".join(self.module + [self.name])

    @property
    def keyed(self) -> bool:
        return any(f.key for f in self.fields)


@dataclasses.dataclass
class Enum:
    """An IDL enum. Its enumerators share a prefix (IDL puts them in the enclosing module's
    scope, so two enums of a module cannot both have NORMAL): ROTOR_NORMAL, ROTOR_HOLD.
    Without it, `names` are what the project writes: "normal", "ramp-down"."""
    module: list[str]
    name: str
    enumerators: list[str]
    source: str

    @property
    def scoped(self) -> str:
        return "::".join(self.module + [self.name])

    @property
    def prefix(self) -> str:
        if len(self.enumerators) < 2:
            return ""
        common = os.path.commonprefix(self.enumerators)
        return common[:common.rfind("_") + 1]

    @property
    def identifiers(self) -> list[str]:
        """The enumerators without their prefix, lower case: C++ and Python names."""
        return [e[len(self.prefix):].lower() for e in self.enumerators]

    @property
    def names(self) -> list[str]:
        """The text form, as reported in messages, records and logs ("state-lost")."""
        return [i.replace("_", "-") for i in self.identifiers]

    def value(self, name: str) -> int:
        """The ordinal of a text name; KeyError if it is none of them."""
        if name not in self.names:
            raise KeyError(f"{name!r} is not a {self.scoped}: expected one of {', '.join(self.names)}")
        return self.names.index(name)


class IdlError(Exception):
    pass


_TOKEN = re.compile(r"\s*(?:(@\w+)|(\w+)|(::)|([{};\[\]<>,]))")


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def parse_files(paths: list[str]) -> list[Struct]:
    """Parse the given IDL files (and what they #include) into structs, in dependency order."""
    return parse_model(paths)[0]


def parse_enums(paths: list[str]) -> list[Enum]:
    """The enums of the given IDL files (and what they #include), in declaration order."""
    return parse_model(paths)[1]


def enum_by_name(enums: list[Enum], name: str) -> Enum:
    """The enum called `name` (unscoped, "RotorMode") or `scoped` ("tandem::RotorMode")."""
    for e in enums:
        if name in (e.name, e.scoped):
            return e
    raise KeyError(name)


def parse_model(paths: list[str]) -> tuple[list[Struct], list[Enum]]:
    """Structs (in dependency order) and enums of the given IDL files and their #includes."""
    seen: set[str] = set()
    structs: list[Struct] = []
    enums: list[Enum] = []

    def parse_one(path: str) -> None:
        path = os.path.abspath(path)
        if path in seen:
            return
        seen.add(path)
        with open(path, encoding="utf-8") as f:
            text = f.read()
        for inc in re.findall(r'^\s*#include\s+"([^"]+)"', text, flags=re.M):
            parse_one(os.path.join(os.path.dirname(path), inc))
        text = re.sub(r"^\s*#[^\n]*", "", text, flags=re.M)
        new_structs, new_enums = _parse_text(_strip_comments(text), path, structs, enums)
        structs.extend(new_structs)
        enums.extend(new_enums)

    for p in paths:
        parse_one(p)
    return structs, enums


def _parse_text(text: str, source: str, known: list[Struct],
                known_enums: list[Enum]) -> tuple[list[Struct], list[Enum]]:
    tokens = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise IdlError(f"{source}: cannot parse near: {text[pos:pos+40]!r}")
        tokens.append(next(g for g in m.groups() if g is not None))
        pos = m.end()
    out: list[Struct] = []
    out_enums: list[Enum] = []
    enumerators_seen = {(tuple(e.module), n) for e in known_enums for n in e.enumerators}
    module: list[str] = []
    i = 0
    annotations: list[str] = []
    known_names = {s.scoped for s in known}

    def resolve(name: str) -> str:
        if name in PRIMITIVES:
            return name
        for depth in range(len(module), -1, -1):
            cand = "::".join(module[:depth] + [name])
            if cand in known_names:
                return cand
        raise IdlError(f"{source}: unknown type {name!r}")

    while i < len(tokens):
        t = tokens[i]
        if t == "module":
            module.append(tokens[i + 1])
            if tokens[i + 2] != "{":
                raise IdlError(f"{source}: expected '{{' after module {tokens[i+1]}")
            i += 3
        elif t == "}":
            # end of module: "};"
            module.pop()
            i += 2 if i + 1 < len(tokens) and tokens[i + 1] == ";" else 1
        elif t.startswith("@"):
            annotations.append(t)
            i += 1
        elif t == "enum":
            name = tokens[i + 1]
            if tokens[i + 2] != "{":
                raise IdlError(f"{source}: expected '{{' after enum {name}")
            i += 3
            enumerators: list[str] = []
            while tokens[i] != "}":
                if tokens[i] == ",":
                    i += 1
                    continue
                if (tuple(module), tokens[i]) in enumerators_seen:
                    raise IdlError(f"{source}: enumerator {tokens[i]} of enum {name} is declared twice "
                                   f"in module {'::'.join(module)}")
                enumerators_seen.add((tuple(module), tokens[i]))
                enumerators.append(tokens[i])
                i += 1
            i += 2  # "};"
            if not enumerators:
                raise IdlError(f"{source}: enum {name} has no enumerators")
            out_enums.append(Enum(list(module), name, enumerators, source))
            annotations = []
        elif t == "struct":
            name = tokens[i + 1]
            if tokens[i + 2] != "{":
                raise IdlError(f"{source}: expected '{{' after struct {name}")
            i += 3
            fields: list[Field] = []
            member_ann: list[str] = []
            while tokens[i] != "}":
                if tokens[i].startswith("@"):
                    member_ann.append(tokens[i])
                    i += 1
                    continue
                type_name = tokens[i]
                i += 1
                while tokens[i] == "::":
                    type_name += "::" + tokens[i + 1]
                    i += 2
                if type_name == "string" and tokens[i] == "<":
                    i += 3  # bounded string: string<N>
                fname = tokens[i]
                i += 1
                array = None
                if tokens[i] == "[":
                    array = int(tokens[i + 1])
                    i += 3
                if tokens[i] != ";":
                    raise IdlError(f"{source}: expected ';' after member {name}.{fname}")
                i += 1
                fields.append(Field(fname, resolve(type_name), array, "@key" in member_ann))
                member_ann = []
            i += 2  # "};"
            s = Struct(list(module), name, fields, "@final" in annotations, source)
            if not s.final:
                raise IdlError(f"{source}: struct {s.scoped} must be @final (vendor interoperability)")
            out.append(s)
            known_names.add(s.scoped)
            annotations = []
        else:
            raise IdlError(f"{source}: unexpected token {t!r}")
    return out, out_enums


def struct_by_name(structs: list[Struct], scoped: str) -> Struct:
    for s in structs:
        if s.scoped == scoped:
            return s
    raise KeyError(scoped)


if __name__ == "__main__":
    model_structs, model_enums = parse_model(sys.argv[1:])
    for s in model_structs:
        print(s.scoped, [(f.name, f.idl_type, f.array, f.key) for f in s.fields])
    for e in model_enums:
        print(e.scoped, e.names)
