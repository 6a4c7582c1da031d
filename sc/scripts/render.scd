// Headless offline render, run by `breather render`: renders the text in
// $BREATHER_TEXT_FILE into $BREATHER_WORK (stems.wav, timeline.tsv) with the preset
// $BREATHER_PRESET and the settings $BREATHER_SET ("name=value;name=value").
// Prints "BREATHER-ERROR <message>" and exits 2 on bad input, 1 when the render fails.
(
var fail = { |message, code = 2| ("BREATHER-ERROR " ++ message).postln; code.exit };
Routine {
	var textPath = "BREATHER_TEXT_FILE".getenv, work = "BREATHER_WORK".getenv;
	var preset = ("BREATHER_PRESET".getenv ? "neutral"), settings = ("BREATHER_SET".getenv ? "");
	var port = "BREATHER_SIDECAR_PORT".getenv !? (_.asInteger);
	var pairs = [], params, render, why, text;
	settings.split($;).reject(_.isEmpty).do { |item|
		var parts = item.split($=), value;
		if(parts.size != 2) { fail.("--set takes name=value, not %".format(item.quote)) };
		value = parts[1].stripWhiteSpace;
		if(value.isEmpty or: { "^[-+]?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][-+]?[0-9]+)?$".matchRegexp(value).not }) {
			fail.("--set %: % is not a number".format(parts[0], value.quote))
		};
		pairs = pairs ++ [parts[0].stripWhiteSpace.asSymbol, value.asFloat];
	};
	try { BreathParams.checkStrictly(*pairs); params = BreathParams.preset(preset, *pairs) } { |error| fail.(error.errorString.replace("ERROR: ", "")) };
	text = File.readAllString(textPath);
	render = BreatherRender(text, work, params, port);
	render.stems = "BREATHER_STEMS".getenv == "1";
	why = render.run;
	if(why.notNil) { fail.(why, 1) };
	"BREATHER-OK % groups".format(render.timeline.size).postln;
	0.exit;
}.play(AppClock);
)
