"""aop: an agent-oriented programming language and interpreter on a simulated transputer network."""

__version__ = "0.1.0"
