/*
BreatherSettings: what a character asks the sidecar with its breath groups, besides its
parameters: the TTS `voice` (an id as `breather voices` lists them, espeak-ng's or Piper's;
set to "" for the default: BreatherProtocol.voiceFor, espeak-ng's voice of the language;
`voice` answers the voice that speaks) and `lang` (espeak-ng's names; "" is English),
the pause `markers`, the placement `style` (\reading, \spontaneous, \paper) and the `seed`
of the breaths' variation (BreathVariation).

One value, checked when set, for the real-time Breather, an offline BreatherRender and the
turns of a BreatherDialogue alike. `lowLevel` gives the low-level parameters the planner
works from (Equation 1's, with the style and the seed), and `groupRequestArgs` the
arguments of a /breather/group request for them.
*/
BreatherSettings {
	var asked = "", <lang = "", <markers = "", <style, <seed;

	*new { |seed| ^super.new.init(seed) }

	init { |argSeed|
		style = BreatherProtocol.defaultStyle;
		this.seed = argSeed ? BreathVariation.defaultSeed;
	}

	// The voice that speaks: the one set, or the default of the language.
	voice { ^BreatherProtocol.voiceFor(asked, lang) }

	voice_ { |string| asked = this.class.checkWord(string, "voice") }

	lang_ { |string| lang = this.class.checkWord(string, "lang") }

	markers_ { |string| markers = BreatherProtocol.checkMarkers(string) }

	style_ { |name| style = BreatherProtocol.checkStyle(name) }

	seed_ { |value| seed = BreathVariation.checkSeed(value) }

	// A voice or language name, as espeak-ng spells them; nothing else reaches the sidecar.
	*checkWord { |string, what|
		if(string.isKindOf(String).not or: { string.every { |c| c.isAlphaNum or: { "-_/.:".includes(c) } }.not }) {
			Error("Breather.%: give letters, digits, - _ / . or :, not %".format(what, string.asCompileString)).throw
		};
		^string
	}

	// `params`' low-level parameters (a BreathParams) with the style and the seed.
	lowLevel { |params| ^params.lowLevel.put(\style, style).put(\seed, seed) }

	groupRequestArgs { |textId, offset, low, serial = 0|
		^BreathPlanner.groupRequestArgs(textId, offset, low, markers, lang, this.voice, style, serial)
	}
}
