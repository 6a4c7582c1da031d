/*
BreatherSpeechBuffers: the buffers of an offline render's speech, taken in turn.

Each group's speech is read into a buffer shortly before its inspiration and freed shortly
after its speech ends, so only a few are in use at any time, however long the take: a render
that streams its Score (BreatherNRTStream) cannot know how many groups will come, and takes
its buffer numbers from this ring. The groups ask in time order; a buffer asked for while it
is still held throws an Error, which would take more groups at once than the ring holds.
*/
BreatherSpeechBuffers {
	var buffers, freeAt, next = 0;

	*new { |nrt, size| ^super.new.prInit(nrt, size) }

	prInit { |nrt, size|
		buffers = size.collect { Buffer(nrt) };
		freeAt = Array.fill(size, -inf);
	}

	size { ^buffers.size }

	// The next Buffer, for a group's speech read at `read` and freed at `free` (seconds).
	take { |read, free|
		var k = next;
		if(freeAt[k] > read) {
			Error("BreatherSpeechBuffers: more than % groups' speech at once".format(buffers.size)).throw
		};
		freeAt[k] = free;
		next = (next + 1) % buffers.size;
		^buffers[k]
	}
}
