// Headless offline dialogue render, run by `breather render --dialogue`: renders the turns
// listed in $BREATHER_TURNS (lines of "name<TAB>text path", in order) with the cast in
// $BREATHER_CAST (lines of "name<TAB>preset<TAB>style<TAB>seed<TAB>voice<TAB>settings<TAB>where", the
// settings as "name=value;name=value", the voice "" for the default, `where` the script's file
// and line that cast the character, which starts the message of an error in them) and the breath
// recordings $BREATHER_BREATH_SOUNDS (a folder, "" for the default set) into the folder
// $BREATHER_WORK, through BreatherDialogue.
// Prints "BREATHER-ERROR <status> <message>" and exits with that status: 2 on bad input or
// a full disk, 1 when the render fails (render.scd says why the status is in the line too).
(
// `exit` lets the Routine run on until sclang has shut down: it waits here, so that nothing
// after a failure starts (a render would launch a scsynth that sclang leaves behind).
var fail = { |message, code = 2| "BREATHER-ERROR % %".format(code, message).postln; code.exit; nil.alwaysYield };
var rows = { |path| File.readAllString(path).split($\n).reject(_.isEmpty).collect { |line| line.split($\t) } };
var clean = { |error| error.errorString.replace("ERROR: ", "") };
// Ends this sclang when `breather` stops the take or is gone (BreatherParentWatch).
BreatherParentWatch.fromEnvironment;
Routine {
	var port = "BREATHER_SIDECAR_PORT".getenv !? (_.asInteger);
	var cast = Dictionary.new, turns, sounds, dialogue, why, failed;
	try { sounds = "BREATHER_BREATH_SOUNDS".getenv !? { |path| if(path.notEmpty) { BreathSounds(path) } } } { |error| failed = clean.(error) };
	failed !? { fail.(failed) };
	rows.("BREATHER_CAST".getenv).do { |row|
		try {
			cast[row[0]] = (params: BreatherRender.paramsFrom(row[1], row[5] ? ""), style: row[2],
				seed: BreathVariation.checkSeed(row[3].asInteger), voice: row[4] ? "", breathSounds: sounds);
		} { |error| failed = failed ? "%: %".format(row[6] ? row[0], clean.(error)) };
	};
	failed !? { fail.(failed) };
	turns = rows.("BREATHER_TURNS".getenv).collect { |row| [row[0], File.readAllString(row[1])] };
	try { dialogue = BreatherDialogue(turns, cast, "BREATHER_WORK".getenv, port) } { |error| failed = clean.(error) };
	failed !? { fail.(failed) };
	// For `breather render`'s progress bar: each group's end, as a byte offset of all the turns.
	dialogue.onGroup = { |offset| "BREATHER-PROGRESS 0 %".format(offset).postln };
	dialogue.onPhase = { |words| "BREATHER-PHASE 0 %".format(words).postln };
	dialogue.releaseSidecarEarly = true;
	why = dialogue.run;
	if(why.notNil) { fail.(why, if(dialogue.failedToWrite) { 2 } { 1 }) };
	"BREATHER-OK % turns of % characters".format(turns.size, dialogue.names.size).postln;
	0.exit;
}.play(AppClock);
)
