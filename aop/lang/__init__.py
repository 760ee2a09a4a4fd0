"""The AOP language front end: grammar, AST with source spans, checker, located diagnostics.

    parse_file(path) -> Program            parse one .aop file (DiagnosticError on bad input)
    parse_source(text, path) -> Program    parse text
    check_files(paths) -> (programs, diagnostics)   parse and check files together; never raises
    load_programs(paths) -> [Program]      parse and check; DiagnosticError if any error

The reference is docs/language.md.
"""

from . import ast
from .checker import check_files, check_programs, load_programs
from .diagnostics import Diagnostic, DiagnosticError, render_all
from .parser import decode_source, parse_file, parse_source

__all__ = ["ast", "check_files", "check_programs", "load_programs", "Diagnostic", "DiagnosticError",
           "render_all", "decode_source", "parse_file", "parse_source"]
