// For tests/python/test_quark.py: installs the quark at $BREATHER_QUARK with Quarks.install,
// into the language configuration this sclang was started with, and exits.
(
var quark = Quarks.install("BREATHER_QUARK".getenv);
"QUARK % %".format(quark !? _.name, quark !? _.version).postln;
"INCLUDES %".format(LanguageConfig.includePaths.join("|")).postln;
0.exit;
)
