"""The tools that read a mirror: ``view`` (``viewer`` and its page in ``web/``), ``record``,
``keys`` and ``oscquery`` (``oscquery_tree`` describes the address space), on ``mirror``'s
reading of frames and events and ``loopback_http``'s small HTTP rules.

They speak only the documented protocols (``breather.protocol``): they import nothing of the
sidecar or of ``offline``.
"""
