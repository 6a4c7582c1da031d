"""Takes: offline renders (``takes``, with sclang in NRT), batches of them (``batch``) and
dialogues (``dialogue``), the real-time demo, and the files of a take (``report``: the take's
files in ``takefiles``, its plot in ``plot``, its figures in ``stats``).

It uses the sidecar (its own, started as ``python -m breather serve``) and the protocol; the
sidecar and the clients import nothing of it.
"""
