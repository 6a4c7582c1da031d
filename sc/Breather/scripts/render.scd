// Headless offline render, run by `breather render`: renders each text named in the
// file $BREATHER_JOBS (lines of "text path<TAB>work folder") into its work folder
// (take.wav or stems.wav, frames.wav, timeline.tsv), with the preset $BREATHER_PRESET and
// the settings $BREATHER_SET ("name=value;name=value"), the style $BREATHER_STYLE, the seed
// $BREATHER_SEED and the breath recordings $BREATHER_BREATH_SOUNDS (a folder, "" for the
// default set), all in one session.
// Prints "BREATHER-ERROR <status> <message>" and exits with that status: 2 on bad input or
// a full disk, 1 when a render fails. The status is in the line too, since sclang does not
// always pass its exit status on (after an NRT render it exits 0 whatever it was told).
(
// `exit` lets the Routine run on until sclang has shut down: it waits here, so that nothing
// after a failure starts (a render would launch a scsynth that sclang leaves behind).
var fail = { |message, code = 2| "BREATHER-ERROR % %".format(code, message).postln; code.exit; nil.alwaysYield };
// Ends this sclang when `breather` stops the take or is gone (BreatherParentWatch).
BreatherParentWatch.fromEnvironment;
Routine {
	var jobs = File.readAllString("BREATHER_JOBS".getenv).split($\n).reject(_.isEmpty).collect { |line| line.split($\t) };
	var preset = ("BREATHER_PRESET".getenv ? "neutral"), settings = ("BREATHER_SET".getenv ? "");
	var port = "BREATHER_SIDECAR_PORT".getenv !? (_.asInteger);
	var params, count = 0, sounds, seed;
	try { params = BreatherRender.paramsFrom(preset, settings) } { |error| fail.(error.errorString.replace("ERROR: ", "")) };
	try {
		sounds = "BREATHER_BREATH_SOUNDS".getenv !? { |path| if(path.notEmpty) { BreathSounds(path) } };
		seed = BreathVariation.checkSeed(("BREATHER_SEED".getenv ? BreathVariation.defaultSeed.asString).asInteger);
	} { |error| fail.(error.errorString.replace("ERROR: ", "")) };
	jobs.do { |job, jobIndex|
		var render = BreatherRender(File.readAllString(job[0]), job[1], params, port), why;
		// For `breather render`'s progress bar: each group's end, as a byte offset of the text.
		render.onGroup = { |offset| "BREATHER-PROGRESS % %".format(jobIndex, offset).postln };
		render.onPhase = { |words| "BREATHER-PHASE % %".format(jobIndex, words).postln };
		// `breather render` stops its sidecar when the last text's NRT render begins.
		render.releaseSidecarEarly = true;
		render.stems = "BREATHER_STEMS".getenv == "1";
		"BREATHER_STYLE".getenv !? { |style| if(style.notEmpty) { render.style = style } };
		"BREATHER_VOICE".getenv !? { |voice| render.voice = voice };
		render.seed = seed;
		render.breathSounds = sounds;
		why = render.run;
		// A disk that cannot take the files is the user's to mend, as bad input is: status 2.
		if(why.notNil) { fail.("%: %".format(job[0], why), if(render.failedToWrite) { 2 } { 1 }) };
		count = count + render.timeline.size;
	};
	"BREATHER-OK % takes, % groups".format(jobs.size, count).postln;
	0.exit;
}.play(AppClock);
)
