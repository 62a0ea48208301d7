"""The expression language over task names: parsing (:mod:`.parse`) and printing (:mod:`.format`).

Everything that names a skill uses this package's one name rule, :func:`is_valid_name` /
:func:`check_name`.
"""

from .format import to_latex, to_text
from .parse import (
    MAX_DEPTH,
    MAX_TEXT_LENGTH,
    LogicError,
    ParseError,
    as_expr,
    check_name,
    expr_depth,
    is_valid_name,
    parse,
)

__all__ = [
    "LogicError",
    "ParseError",
    "parse",
    "as_expr",
    "expr_depth",
    "is_valid_name",
    "check_name",
    "to_text",
    "to_latex",
    "MAX_TEXT_LENGTH",
    "MAX_DEPTH",
]
