/*
BreatherTakes: one set of breath takes (a BreathSounds) loaded on one server, shared by
every character there that plays it.

Characters that play the same sound set on a server (the default one, or the same folder
holding the same files) share one set of buffers, so a crowd costs one set, not one a
character. `retain` (from a Routine) gives the set for a server and a BreathSounds: the
first caller loads it, later ones wait for that load and are counted in. `release` counts
one out; when the last user lets go, the set is forgotten at once (a later `retain` loads
anew) and its buffers are freed `delay` seconds later, after the longest breath that may
still be reading them. A set that fails to load is forgotten too, and says why in `failure`.

For an NRT Score (a server that never boots) `private` takes buffer numbers for a set of
one's own and gives the messages that load it, with no message sent.

It also keeps the set every character plays unless it is given its own (`defaultSounds`,
Breather.loadBreathSounds): the checkout's sounds/breaths until another is loaded.
*/
BreatherTakes {
	// The buffers are freed this long after the nodes that may read them.
	classvar <bufferMargin = 0.1;
	// How long a server may take to load a set before the load fails.
	classvar <loadLimit = 10;
	// Server -> key (BreatherTakes.keyOf) -> the shared set.
	classvar shared;
	// The set loaded with loadDefault; nil for the checkout's (BreathSounds.default).
	classvar loadedDefault;
	var <server, <sounds, <key, <noseBufs, <mouthBufs, <users = 0, <failure, loading = false, loadedAll;

	*initClass { shared = IdentityDictionary.new }

	*new { |server, sounds, key| ^super.newCopyArgs(server, sounds ? BreathSounds.default, key).init }

	*defaultSounds { ^loadedDefault ? BreathSounds.default }

	// A folder of nose* and mouth* takes (BreathSounds) as the default set, or nil for the
	// checkout's; throws, and changes nothing, when the folder will not do. Returns the set.
	*loadDefault { |path|
		var loaded = path !? { BreathSounds.from(path) };
		loadedDefault = loaded;
		^loaded
	}

	// The condition the other users wait on, signalled once the set is loaded.
	init { loadedAll = CondVar.new }

	// What makes two BreathSounds the same set: the folder, and each take's path, length and gain.
	*keyOf { |sounds|
		^([sounds.folder] ++ (sounds.nose ++ sounds.mouth).collect { |t| [t[\path], t[\frames], t[\gain].round(1e-6)] })
			.asCompileString
	}

	// From a Routine, on a running server: the shared set of `sounds` (nil: the default
	// set), loaded, with the caller counted in; or a set whose `failure` says why not (and
	// that counts no one).
	*retain { |server, sounds|
		var set, key;
		sounds = sounds ? BreathSounds.default;
		key = this.keyOf(sounds);
		set = shared[server] !? { |sets| sets[key] };
		if(set.isNil) {
			set = this.new(server, sounds, key);
			shared[server] = (shared[server] ?? { Dictionary.new }).put(key, set);
			set.prLoad;
		} { set.prAwait };
		if(set.prLoading) { ^this.new(server, sounds, nil).prFail("the breath takes were still loading after % s".format(loadLimit * 2)) };
		set.failure ?? { set.prCountIn };
		^set
	}

	// The sets loaded on `server` now, each with its users.
	*on { |server| ^(shared[server] !? { |sets| sets.values.asArray }) ? [] }

	// After a reboot the server has none of them: forget them without freeing their numbers.
	*forget { |server| shared.removeAt(server) }

	// A set of one's own for an NRT Score: buffer numbers, no message sent (see `messages`).
	*private { |server, sounds| ^this.new(server, sounds, nil).prAllocate }

	// The messages that load every take, its first channel.
	messages {
		^[noseBufs -> sounds.nose, mouthBufs -> sounds.mouth].collect { |pair|
			[pair.key, pair.value].flop.collect { |bt| bt[0].allocReadChannelMsg(bt[1][\path], channels: [0]) }
		}.flatten(1)
	}

	buffers { ^(noseBufs ? []) ++ (mouthBufs ? []) }

	// One user lets go. The last one frees the buffers `delay` s from now (nil: at once).
	release { |delay|
		if(key.notNil) {
			users = (users - 1).max(0);
			if(users > 0) { ^this };
			this.prForget;
		};
		this.prFree(delay);
	}

	printOn { |stream| stream << "BreatherTakes(" << sounds.folder.quote << ", " << users << " users)" }

	prCountIn { users = users + 1 }

	prLoading { ^loading }

	prFail { |why| failure = why }

	prForget {
		var sets = shared[server];
		if(sets.notNil and: { sets[key] === this }) { sets.removeAt(key) };
	}

	prFree { |delay|
		var bufs = this.buffers;
		noseBufs = mouthBufs = nil;
		if(delay.isNil) { bufs.do(_.free) } {
			SystemClock.sched(delay + bufferMargin, { bufs.do(_.free); nil });
		};
	}

	// Buffer numbers for every take; a String when the server has too few.
	prAllocate {
		var taken = List.new;
		try {
			noseBufs = sounds.nose.collect { taken.add(Buffer(server)).last };
			mouthBufs = sounds.mouth.collect { taken.add(Buffer(server)).last };
		} {
			taken.do(_.free);
			noseBufs = mouthBufs = nil;
			failure = "the server has no room for % more buffers (options.numBuffers is %)".format(
				sounds.nose.size + sounds.mouth.size, server.options.numBuffers);
		};
	}

	// Load the takes and check, from the server, that each holds frames. Callers that come
	// meanwhile wait in prAwait.
	prLoad {
		var told, bufs;
		loading = true;
		this.prAllocate;
		if(failure.isNil) {
			bufs = this.buffers;
			server.sendBundle(nil, *this.messages);
			told = BreatherSync.info(bufs, loadLimit);
			failure = case
			{ told.not } { "the server did not load the breath takes in % s".format(loadLimit) }
			{ bufs.any { |buf| buf.numFrames.isNil or: { buf.numFrames == 0 } } } {
				"the server could not read the breath takes of %".format(sounds.folder)
			};
			failure !? { this.prFree };
		};
		failure !? { this.prForget };
		loading = false;
		loadedAll.signalAll;
	}

	prAwait { loadedAll.waitFor(loadLimit * 2, { loading.not }) }
}
