"""The sidecar: text into breath groups, each spoken by TTS into a measured WAV file, answered
over OSC (``service``). It imports nothing of ``offline`` or ``clients``: both may use it.

``groups`` places the breath groups (``syllables``, ``normalize`` and ``cmu`` count them),
``texts`` holds SuperCollider's texts, ``tts`` speaks, ``measure`` measures, ``cache`` keeps
the renders and ``speech`` puts the three together; ``service`` is the OSC service and the
process around it.
"""
