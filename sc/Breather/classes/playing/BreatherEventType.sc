/*
BreatherEventType: the Event type \breather, so that Patterns play characters.

    Pbind(\type, \breather, \who, b, \text, Pseq(["One line.", "Another."]), \capacityLung, 90, \dur, 4).play;

Each event sets the BreathParams it names on its character (\who, a Breather), then queues
its \text (if any) with `say`: its parameters apply from the next breath group on, so to the
text it brings when the character is not speaking already. The event's \dur spaces the
lines as any Pattern's; a text still queued waits its turn. Bad input in one event (no
character, an unknown value) is posted and the pattern plays on.
*/
BreatherEventType {
	*initClass {
		Class.initClassTree(Event);
		Class.initClassTree(BreathParams);
		Event.addEventType(\breather, {
			var who = ~who, text = ~text, pairs;
			if(who.isKindOf(Breather).not) {
				"Event \\breather: \\who must be a Breather, not %".format(who.asCompileString).warn;
			} {
				pairs = BreathParams.keys.select { |key| currentEnvironment[key].notNil }
					.collect { |key| [key, currentEnvironment[key]] }.flatten(1);
				try {
					if(pairs.notEmpty) { who.set(*pairs) };
					text !? { who.say(text.asString) };
				} { |error| "Event \\breather: %".format(error.errorString).warn };
			};
		});
	}
}
