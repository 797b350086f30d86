"""hybridnav: Low, Leow & Ang's hybrid mobile-robot architecture (AAMAS 2002), reproduced."""

__version__ = "0.1.0"
