/*
BreatherUserPresets: your own presets, a file per preset in a user folder.

A preset file is data, not code: one `name value` pair a line (a parameter of BreathParams
and a number), with blank lines and lines starting with # left out. It is read back by
parsing those pairs, never by interpreting the file, so a preset that came from somewhere
else can do nothing but set parameters. A low-level parameter in a file is pinned, as with
`set`. A file with a bad line (an unknown name, a value that is not a number, or one out of
its range) is refused whole, with a message that names the file and the line.

The folder is `Platform.userAppSupportDir +/+ "Breather/presets"` unless `dir` is set; a
preset's name is its file name without ".preset" (letters, digits, _ and -).
*/
BreatherUserPresets {
	classvar <>dir, <extension = "preset";

	*folder { ^dir ?? { Platform.userAppSupportDir +/+ "Breather" +/+ "presets" } }

	*checkName { |name|
		var string;
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not }) {
			Error("BreatherUserPresets: a preset name must be a Symbol or String, not %".format(name.asCompileString)).throw
		};
		string = name.asString;
		if(string.isEmpty or: { string.size > 64 } or: {
			string.every { |c| c.isAlphaNum or: { c == $_ } or: { c == $- } }.not
		}) {
			Error("BreatherUserPresets: preset name % may hold only letters, digits, _ and - (at most 64)"
				.format(string.quote)).throw
		};
		^string.asSymbol
	}

	*pathFor { |name| ^this.folder +/+ "%.%".format(this.checkName(name), extension) }

	// The names of the presets in the folder, sorted.
	*names {
		^(this.folder +/+ ("*." ++ extension)).pathMatch.collect { |path|
			path.basename.splitext[0]
		}.select { |string|
			string.notEmpty and: { string.every { |c| c.isAlphaNum or: { c == $_ } or: { c == $- } } }
		}.collect(_.asSymbol).sort
	}

	*exists { |name| ^File.exists(this.pathFor(name)) }

	// Write the parameters (a BreathParams, or pairs) as the preset `name`; returns its path.
	*save { |name, params|
		var path = this.pathFor(name), text;
		params = BreathParams.from(params);
		text = this.format(params, name);
		File.mkdir(this.folder);
		File.use(path, "w", { |file| file.write(text) });
		^path
	}

	// The text of a preset file for `params`.
	*format { |params, name|
		var lines = ["# Breather preset %: one parameter and its value a line".format(name ? "")];
		params.storeArgs.pairsDo { |key, value| lines = lines.add("% %".format(key, value.asFloat.asStringPrec(12))) };
		^lines.join("\n") ++ "\n"
	}

	// The name, value pairs of the preset `name`, checked; throws when the file will not do.
	*read { |name|
		var path = this.pathFor(name), text;
		if(File.exists(path).not) {
			Error("BreatherUserPresets: no preset % (looked for %)".format(name.asString.quote, path)).throw
		};
		text = File.readAllString(path);
		^this.parse(text, path)
	}

	// Name, value pairs from the text of a preset file. `source` names it in messages.
	*parse { |text, source = "the preset"|
		var pairs = [];
		if(text.isKindOf(String).not) { Error("BreatherUserPresets: a preset is text, not %".format(text.class.name)).throw };
		text.split($\n).do { |line, i|
			var words, key, value;
			line = line.replace("\r", "").stripWhiteSpace;
			if(line.notEmpty and: { line[0] != $# }) {
				words = line.split($ ).reject(_.isEmpty);
				if(words.size != 2) {
					Error("BreatherUserPresets: %, line %: give a name and a number, not %".format(source, i + 1, line.quote)).throw
				};
				key = words[0].asSymbol;
				if(BreathParams.specs[key].isNil) {
					Error("BreatherUserPresets: %, line %: unknown parameter %".format(source, i + 1, words[0].quote)).throw
				};
				if(this.isNumber(words[1]).not) {
					Error("BreatherUserPresets: %, line %: % is not a number".format(source, i + 1, words[1].quote)).throw
				};
				value = words[1].asFloat;
				try { BreathParams.checkStrictly(key, value) } { |error|
					Error("BreatherUserPresets: %, line %: %".format(source, i + 1, error.errorString)).throw
				};
				pairs = pairs ++ [key, value];
			};
		};
		^pairs
	}

	*isNumber { |string|
		// The pattern is the receiver of matchRegexp.
		^string.size < 40 and: { "^[-+]?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][-+]?[0-9]+)?$".matchRegexp(string) }
	}

	// A BreathParams from the preset `name`.
	*load { |name| ^BreathParams(*this.read(name)) }

	*delete { |name|
		var path = this.pathFor(name);
		if(File.exists(path)) { File.delete(path) };
	}
}
