// Breather conversation: two characters taking turns, placed in the stereo field, mirrored to
// one animation client, and morphing mood as the exchange goes on.
// Evaluate the blocks one by one in the SuperCollider IDE (see examples/quickstart.scd first).
// The help: Breather (converse, morph, pan), BreatherConversation, BreatherDialogue.

(
~ada = Breather(s, \ada).pan_(-0.6);
~bob = Breather(s, \bob).pan_(0.6).preset(\elderly);
)

// 1. Turns. Each answer is breathed in for while the question is still being said, and starts
// about 576 ms after it ends (BreatherConversation.answerGap, Torreira et al. 2015).
Breather.converse([
	[~ada, "Are you coming down to the harbour tonight?"],
	[~bob, "In a minute. I am looking for my coat, and then for my other shoe."],
	[~ada, "Your shoe is by the door, where you left it yesterday."]
]);

// Answers that come into the end of the question: a quarter of a second of overlap.
Breather.converse([[~bob, "Did you hear that?"], [~ada, "Hear what?"]], 0.25);

// 2. Both characters mirror to the same client, so an animation sees the whole exchange
// (the viewer: `.venv/bin/breather view --osc-port 9000`, then open the page it prints).
[~ada, ~bob].do { |who| who.addClient(NetAddr("127.0.0.1", 9000)) };

// 3. Mood over a conversation: ada grows anxious over eight seconds while she asks again.
~ada.morph(\calm, \anxious, 8);
Breather.converse([[~ada, "Are you sure you locked the door? I really think we should go back."],
	[~bob, "I am sure. I locked it twice."]]);

// 4. Each character to its own effect: bob's voice and breaths through a small room.
(
~room = Bus.audio(s, 2);
~reverb = { FreeVerb.ar(In.ar(~room, 2), 0.3, 0.5) }.play(addAction: \addToTail);
~bob.out = ~room;
)

~bob.say("Now I sound as if I were in the next room.");

(~bob.out = 0; ~reverb.free; ~room.free;)

// 5. Offline, the same turn-taking renders a script with a stem per character:
//    .venv/bin/breather render --dialogue examples/dialogue.txt --out out
// (see BreatherDialogue for the script's format: "NAME: line", and "@NAME preset=..." casts).

(~ada.free; ~bob.free;)
