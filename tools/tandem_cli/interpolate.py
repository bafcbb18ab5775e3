"""Compose-style variable interpolation: $VAR, ${VAR}, ${VAR:-d}, ${VAR-d}, ${VAR:?e}, ${VAR?e},
${VAR:+r}, ${VAR+r} and $$ (a literal $). Defaults may themselves contain ${...}."""

import re

from .errors import UsageError

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_OPERATORS = (":-", "-", ":?", "?", ":+", "+")


def interpolate(text, env, where="value"):
    """Return text with every variable reference replaced from the mapping env.

    An unset variable without a default becomes the empty string, as in compose."""
    out = []
    i = 0
    while i < len(text):
        char = text[i]
        if char != "$":
            out.append(char)
            i += 1
            continue
        nxt = text[i + 1] if i + 1 < len(text) else ""
        if nxt == "$":
            out.append("$")
            i += 2
        elif nxt == "{":
            end = _matching_brace(text, i + 1, where)
            out.append(_expand_braced(text[i + 2:end], env, where))
            i = end + 1
        else:
            match = _NAME.match(text, i + 1)
            if not match:
                raise UsageError(f"{where}: invalid interpolation format in {text!r}: "
                                 f"'$' must start $NAME, ${{NAME...}} or be written $$")
            out.append(env.get(match.group(0), ""))
            i = match.end()
    return "".join(out)


def _matching_brace(text, open_index, where):
    depth = 0
    for index in range(open_index, len(text)):
        if text[index] == "{":
            depth += 1
        elif text[index] == "}":
            depth -= 1
            if depth == 0:
                return index
    raise UsageError(f"{where}: invalid interpolation format in {text!r}: unclosed '${{'")


def _expand_braced(body, env, where):
    match = _NAME.match(body)
    if not match:
        raise UsageError(f"{where}: invalid interpolation format '${{{body}}}': "
                         f"expected a variable name")
    name, rest = match.group(0), body[match.end():]
    if not rest:
        return env.get(name, "")
    operator = next((op for op in _OPERATORS if rest.startswith(op)), None)
    if operator is None:
        raise UsageError(f"{where}: invalid interpolation format '${{{body}}}': "
                         f"expected one of {', '.join(_OPERATORS)} after {name}")
    word = rest[len(operator):]
    value = env.get(name)
    # The ':' forms treat an empty value like an unset one.
    is_set = value is not None and (value != "" or ":" not in operator)
    if operator.endswith("-"):
        return value if is_set else interpolate(word, env, where)
    if operator.endswith("?"):
        if is_set:
            return value
        message = interpolate(word, env, where) or "is required"
        raise UsageError(f"{where}: required variable {name} is missing a value: {message}")
    return interpolate(word, env, where) if is_set else ""


def interpolate_tree(node, env, where="compose"):
    """Interpolate every string value (not mapping keys) in a parsed YAML tree."""
    if isinstance(node, str):
        return interpolate(node, env, where)
    if isinstance(node, list):
        return [interpolate_tree(item, env, f"{where}[{i}]") for i, item in enumerate(node)]
    if isinstance(node, dict):
        return {key: interpolate_tree(value, env, f"{where}.{key}") for key, value in node.items()}
    return node
