/*
BreatherJSON: the one JSON writer of the class library.

What the class library hands to Python as JSON goes through `write`: the OSCQuery process's
description of a character (BreatherOSCQuery), and the tables the tests compare with the
Python side (BreatherProtocol.describe, BreatherFormat.describe). sclang reads JSON itself
(String:parseJSON) but writes none. Events and Dictionaries become objects with their keys
sorted, so the same value is always the same text.
*/
BreatherJSON {
	// JSON of Events, Arrays, Strings, Symbols, numbers (inf and nan as null), Booleans and nil.
	*write { |x|
		^case
		{ x.isNil } { "null" }
		{ x == true } { "true" }
		{ x == false } { "false" }
		{ x.isKindOf(Dictionary) } {
			"{" ++ x.keys.asArray.collect(_.asString).sort.collect { |k|
				this.write(k) ++ ": " ++ this.write(x[k.asSymbol] ?? { x[k] })
			}.join(", ") ++ "}"
		}
		{ x.isKindOf(String) or: { x.isKindOf(Symbol) } } { this.prString(x.asString) }
		{ x.isKindOf(SequenceableCollection) } { "[" ++ x.collect { |y| this.write(y) }.join(", ") ++ "]" }
		{ x.isNumber } { if(x.isNaN or: { x.abs == inf }) { "null" } { x.asString } }
		{ Error("BreatherJSON: % has no JSON".format(x.asCompileString)).throw }
	}

	*prString { |s|
		var out = CollStream.new;
		out << $";
		s.do { |c|
			case
			{ c == $" } { out << "\\\"" }
			{ c == $\\ } { out << "\\\\" }
			{ c.ascii >= 0 and: { c.ascii < 32 } } { out << "\\u%".format(c.ascii.asHexString(4)) }
			{ out << c }
		};
		out << $";
		^out.contents
	}
}
