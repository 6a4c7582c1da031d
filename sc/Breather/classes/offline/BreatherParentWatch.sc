/*
BreatherParentWatch: the sclang of a take from the shell ends when it is told to, or when the
process that started it is gone.

`breather render`, `render --dialogue`, `batch` and `demo` run sclang on a script (takes.py),
with the pid of their own process in $BREATHER_PARENT_PID and a file in the take's work folder
in $BREATHER_STOP_FILE (python: breather.offline.stopping). Their scripts start this first. It
looks every `interval` seconds; when the stop file is there (the take was stopped: Ctrl-C,
SIGTERM, SIGHUP) or the parent is gone (killed, even by SIGKILL, which it cannot catch), it
posts why and exits. sclang's exit runs ShutDown and quits the servers it booted: the NRT
scsynth of a render is killed (BreatherNRTStream) and the demo's server quits; a sidecar it
started watches sclang in turn (`breather serve --parent-pid`). SIGTERM to sclang itself would
run none of this: it ends sclang at once.
*/
BreatherParentWatch {
	classvar <>interval = 0.5;
	// sclang's status when it exits because of this: a take that did not finish.
	const <exitStatus = 1;
	var <parentPid, <stopFile, watcher;

	// The watch the environment asks for (nil when it names neither a parent nor a stop file).
	*fromEnvironment {
		var pid = "BREATHER_PARENT_PID".getenv, file = "BREATHER_STOP_FILE".getenv;
		pid = if(pid.notNil and: { "^[0-9]+$".matchRegexp(pid) }) { pid.asInteger };
		file = if(file.notNil and: { file.notEmpty }) { file };
		^if(pid.notNil or: { file.notNil }) { this.new(pid, file) }
	}

	// Watch the process `parentPid` (an Integer, or nil) and the file `stopFile` (a path, or nil).
	*new { |parentPid, stopFile| ^super.newCopyArgs(parentPid, stopFile).prStart }

	// Whether a process of this pid exists (/proc where there is one, else kill -0).
	*processExists { |pid|
		^if(File.exists("/proc/self")) { File.exists("/proc/" ++ pid) } {
			("kill -0 " ++ pid ++ " 2>/dev/null").systemCmd == 0
		}
	}

	// Why the take is to end now: a sentence, or nil while it goes on.
	why {
		if(stopFile.notNil and: { File.exists(stopFile) }) { ^"the take was stopped" };
		if(parentPid.notNil and: { this.class.processExists(parentPid).not }) {
			^"the process that started it (%) is gone".format(parentPid)
		};
		^nil
	}

	stop { watcher !? { watcher.stop; watcher = nil } }

	prStart {
		// A SkipJack: Cmd-. does not stop it.
		watcher = SkipJack({
			this.why !? { |why|
				"BreatherParentWatch: %: exiting".format(why).postln;
				exitStatus.exit;
				this.stop;  // from inside its own Routine: it waits there for the exit
			}
		}, interval, name: "BreatherParentWatch");
	}
}
