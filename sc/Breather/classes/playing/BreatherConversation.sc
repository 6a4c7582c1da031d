/*
BreatherConversation: characters taking turns, each breathing in before it answers.

`Breather.converse([[ada, "Are you coming?"], [bob, "In a minute."]])` plays the turns in
order. People breathe in before an answer while the other still speaks, and the answer
comes a moment after the question ends: 576 ms after it, as the median, when there is an
in-breath (Torreira et al. 2015; 100 ms without). So when a speaker's last breath group
begins, the one who answers is told to speak `at` (Breather.say) the time that puts its first
voiced sample `answerGap` after the speaker's last one: its `say` comes its `lead` and an
estimated breath ahead, and the breath is fitted to end there, so the gap is exact (on the
logical clock, and so on the server's samples) whatever the estimate and the breath's
variation. An answerer not yet ready (a longer previous turn in its own queue) just answers
when it can. `overlap` (seconds, default 0) makes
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

	// Say turn i now (its speech `at` a time, or as soon as it can), and watch for its last
	// group to time the next one.
	prSay { |i, at|
		var character = turns[i][0], text = turns[i][1];
		index = i;
		this.prUnwatch;
		if(i + 1 >= turns.size) {
			character.say(text, at: at);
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
		character.say(text, at: at);
	}

	// The last group of the speaker began: its speech ends at epoch + time + duration (logical).
	// The answer is said its lead and estimated breath ahead, so that quiet breathing goes on
	// until then; its `at` makes the breath end on time whatever the estimate.
	prAnswer { |i, speaker, group|
		var answerer = turns[i][0];
		var speechEnd = speaker.epoch + group[\time] + group[\duration];
		var at = this.class.answerSpeech(speechEnd, overlap);
		var when = at - answerer.lead - this.firstInspiration(answerer, turns[i][1]);
		SystemClock.schedAbs(when.max(Main.elapsedTime), {
			if(finished.not and: { answerer.freed.not }) { this.prSay(i, at) };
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
