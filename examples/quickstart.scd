// Breather quickstart: evaluate the blocks one by one in the SuperCollider IDE.
// Needs the class library: install the quark, Quarks.install("/path/to/breather/sc/Breather"),
// and recompile; run `make demo` or `make test` once, so that .venv holds the sidecar.

// 1. A character. It boots the server if needed, starts the sidecar, and breathes quietly.
b = Breather(s, \ada);

// 2. Speak. It breathes in before each breath group, at a pause where it can.
b.say("Hello there. I was wondering_ whether you could help me. I seem to have lost my way.");
b.state;        // \idle, \inspiration, \expiration or \hold
b.status;       // \starting, \running, \offline, \failed or \freed

// 3. Mood, age and health through a few parameters (from the next breath group on).
// Calm: deep, slow, through the nose.
b.set(\capacityLung, 120, \mouthVsNose, 0.8, \prosodyRate, 0.85);
b.say("When I am calm, I breathe slowly and deeply, and I can say a great deal on one breath.");
// Anxious: shallow, quick, through the mouth, and audible.
b.set(\capacityLung, 35, \mouthVsNose, 0.1, \amplitudeBreathingSound, 0.9, \prosodyRate, 1.3);
b.say("But when I am anxious, I breathe fast and shallow, and I need air far more often than usual.");
// Pin a low-level value by hand: a long, slow inspiration.
b.set(\lengthInspiration, 1.2);
// Or a whole preset (BreathParams.presets.keys): \calm, \anxious, \elderly, \asthmatic, \loud, \tired, \trained.
b.preset(\elderly);

// 4. Mirror the signals to an animation client (try examples/mirror_client.py), each frame
// time-tagged with when it is heard. Or to an avatar app, in its own words (python/MIRROR.md):
b.addClient(NetAddr("127.0.0.1", 9000));
b.addClient(nil, \vmc);        // VSeeFace and other VMC apps, port 39539
b.addClient(nil, \vrchat);     // VRChat avatar parameters, port 9000
b.addClient(NetAddr("127.0.0.1", 7000), \values);   // TouchDesigner: /breather/ada/lung ...
b.addClient(NetAddr("127.0.0.1", 39540), \vmc, (blend: \arkit));   // ARKit blendshape names

// 5. See the lung, thorax and abdomen while it speaks.
b.say("Watch my chest rise before I speak, and fall while I talk.");
{ In.ar(b.controlBus.index, 3) }.plot(6);

// 6. Several characters share the server and the sidecar. A character may be spoken to
// at once: the text waits until it is ready.
c = Breather(s, \bob); c.say("And I am Bob. I breathe on my own.");
Breather.voices.collect(_.id);   // the TTS voices, for c.voice = "..."


// 7. Stop and free. free gives back every node, bus and buffer.
b.stop;
b.free; c.free;
