/*
BreatherConversation: characters taking turns, each breathing in before it answers.

`Breather.converse([[ada, "Are you coming?"], [bob, "In a minute."]])` plays the turns in
order. People breathe in before an answer while the other still speaks, and the answer
comes a moment after the question ends: 576 ms after it, as the median, when there is an
in-breath (Torreira et al. 2015; 100 ms without). So when a speaker's last breath group
begins, the one who answers is told to speak at the time that puts its first voiced sample
`answerGap` after the speaker's last one: its `say` comes its `lead` (Breather.lead) plus its first
inspiration ahead of that, the inspiration estimated from the length of its text (the
sidecar has not measured it yet, so the gap is right to within the breath's variation). An answerer not yet ready (a longer previous
turn in its own queue) just answers when it can. `overlap` (seconds, default 0) makes
answers come that much earlier, into the end of the question. The characters should mirror
to the same clients (addClient on each) for an animation to see the whole exchange.
Offline, BreatherDialogue (`breather render --dialogue`) follows the same rule, `answerSpeech`.
*/
BreatherConversation {
	// The median gap between a question's end and an answer begun with an in-breath (Torreira et al. 2015).
	classvar <answerGap = 0.576;
	// English prose has about 1.5 syllables a word and 5.5 characters a word with its space.
	classvar <charsPerSyllable = 3.7;
	var <turns, <overlap, <>onDone, index = 0, watcher, watched, <finished = false;

	*new { |turns, overlap = 0| ^super.newCopyArgs(turns, overlap).init }

	init {
		if(turns.isKindOf(SequenceableCollection).not or: { turns.isEmpty }) {
			Error("Breather.converse: give a list of [character, text] turns, not %".format(turns.asCompileString)).throw
		};
		turns.do { |turn, i|
			if(turn.isKindOf(SequenceableCollection).not or: { turn.size != 2 } or: { turn[0].isKindOf(Breather).not }
				or: { turn[1].isKindOf(String).not } or: { turn[1].every(_.isSpace) }) {
				Error("Breather.converse: turn % must be [a Breather, a String to say], not %".format(i, turn.asCompileString)).throw
			};
			if(turn[0].ready.not) { Error("Breather.converse: % is not running (turn %)".format(turn[0].name, i)).throw };
		};
		if(overlap.isNumber.not or: { overlap < 0 }) { Error("Breather.converse: overlap is seconds, 0 or more").throw };
	}

	play {
		this.prSay(0);
	}

	stop {
		this.prUnwatch;
		finished = true;
	}

	// Say turn i now, and watch for its last group to time the next one.
	prSay { |i|
		var character = turns[i][0], text = turns[i][1];
		index = i;
		this.prUnwatch;
		if(i + 1 >= turns.size) {
			character.say(text);
			finished = true;
			onDone.value(this);
			^this
		};
		watched = character;
		watcher = { |who, what, group|
			if(what == \group and: { group[\end] >= text.size }) {
				this.prUnwatch;
				this.prAnswer(i + 1, who, group);
			}
		};
		character.addDependant(watcher);
		character.say(text);
	}

	// The last group of the speaker began: its speech ends at epoch + time + duration (logical).
	prAnswer { |i, speaker, group|
		var answerer = turns[i][0];
		var speechEnd = speaker.epoch + group[\time] + group[\duration];
		var lead = answerer.lead + this.firstInspiration(answerer, turns[i][1]);
		var when = this.class.answerSpeech(speechEnd, overlap) - lead;
		SystemClock.schedAbs(when.max(Main.elapsedTime), {
			if(finished.not and: { answerer.freed.not }) { this.prSay(i) };
			nil
		});
	}

	// The timing rule of an answer, live and offline (BreatherDialogue): its first voiced
	// sample comes `answerGap` after the question's last one (`speechEnd`), `overlap` s earlier.
	*answerSpeech { |speechEnd, overlap = 0| ^speechEnd + answerGap - overlap }

	// How long the answerer's first breath will be, before the sidecar has measured it: sized
	// (BreathPlanner.lengthInspiration) for the speech of its first group, estimated from
	// the text's length, at most the syllable budget.
	firstInspiration { |character, text|
		var low = character.lowLevel;
		var syllables = (text.size / charsPerSyllable).min(low[\lengthUtterance]);
		^BreathPlanner.lengthInspiration(BreathPlanner.estimatedSpeech(syllables, low), low)
	}

	prUnwatch {
		watched !? { watched.removeDependant(watcher) };
		watched = watcher = nil;
	}
}
