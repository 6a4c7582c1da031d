// For tests/python/test_examples.py: compiles every paragraph of every examples/*.scd (the
// lines between blank lines: what one evaluates at a time in the IDE, a line or a block),
// so that an example naming a class or method spelled wrong, or cut in two, is seen.
// Prints "EXAMPLE-BAD file :: code" for each that does not compile, then "EXAMPLES n bad".
// Compiling runs nothing: no server, no sound.
(
var bad = 0, count = 0;
((Breather.rootDir +/+ "examples") +/+ "*.scd").pathMatch.sort.do { |path|
	File.readAllString(path).split($\n).separate { |a, b| b.stripWhiteSpace.isEmpty }.do { |lines|
		var code = lines.join($\n);
		if(code.stripWhiteSpace.notEmpty) {
			count = count + 1;
			if(thisProcess.interpreter.compile(code).isNil) {
				bad = bad + 1;
				"EXAMPLE-BAD % :: %".format(path.basename, code.stripWhiteSpace.replace("\n", " ").keep(120)).postln
			}
		}
	}
};
"EXAMPLES % %".format(count, bad).postln;
0.exit;
)
