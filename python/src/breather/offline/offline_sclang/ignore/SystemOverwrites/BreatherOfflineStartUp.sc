/*
BreatherOfflineStartUp: what the sclang of an offline take leaves out of its start-up.

`breather render` (and `render --dialogue`, and `batch`) runs sclang headless for NRT renders
only, with a language configuration that includes this folder beside the quark (takes.py,
`sclang_command(..., offline=True)`). At start-up sclang builds SynthDefs that only a booted
server uses: SystemSynthDefs' sixteen sets of bus and disk SynthDefs, and FreqScopeView's.
That is 0.2 s of a 0.5 s start on two cores. An NRT take boots no server and sends its own
SynthDefs in its Score, so it loses nothing. The IDE, the demo and the tests compile without
this folder. Its name, SystemOverwrites, is where sclang expects deliberate overwrites of the
class library, so it warns of none; the folder above it, `ignore`, is one sclang never enters
by itself, so that a quark installed from a clone of the whole repository leaves it out.
*/
+ SystemSynthDefs { *initClass { } }

+ FreqScopeView { *initClass { } }
