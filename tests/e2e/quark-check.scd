// For tests/python/test_quark.py: run with the configuration the install wrote; says what
// the installed class library holds and exits. $BREATHER_INSTALLED is the folder installed:
// "outside" counts the files under it, other than the quark's classes, that sclang compiled
// (test classes, the offline start-up's overrides), and names them.
(
var installed = "BREATHER_INSTALLED".getenv ? "", classes = \Breather.asClass !? { |c| c.quarkDir +/+ "classes" } ? "";
var outside = Set.new;
Class.allClasses.do { |c|
	([c] ++ (c.methods ? []) ++ (c.class.methods ? [])).do { |m|
		var file = m.filenameSymbol.asString;
		if(installed.notEmpty and: { file.beginsWith(installed) } and: { file.beginsWith(classes).not }) { outside.add(file) }
	}
};
"CHECK breather % version % synthdefs % sounds % tests % outside %".format(
	\Breather.asClass.notNil, \Breather.asClass !? _.version, \BreatherSynthDefs.asClass !? { |c| c.all.size },
	\BreathSounds.asClass !? { |c| c.default.nose.size > 0 },
	[\TestBreather, \BreatherTestSupport, \BreatherTest].collect(_.asClass).select(_.notNil).size, outside.size).postln;
outside.do { |file| "OUTSIDE %".format(file).postln };
"SOUNDS %".format(\BreathSounds.asClass !? { |c| c.default.folder }).postln;
0.exit;
)
