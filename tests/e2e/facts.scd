// For tests/python/test_protocol_sc.py: prints the facts the class library shares with the
// sidecar, as one JSON line after "FACTS ", and exits.
(
var low = BreathParams.new.lowLevel;
("FACTS {\"protocol\": %, \"version\": %, \"urgencyFactor\": %, \"defaultLengthUtterance\": %, "
	"\"secondsPerSyllable\": %, \"defaultRate\": %, \"markers\": [%], \"valueNames\": [%], \"styles\": [%], \"defaultStyle\": %, \"defaultSeed\": %, \"maxSeed\": %, \"presets\": [%], \"mirror\": %}").format(
	BreatherProtocol.describe, Breather.version.quote, BreathParams.urgencyFactor,
	low[\lengthUtterance].asStringPrec(17), BreathPlanner.secondsPerSyllable, BreathPlanner.defaultRate,
	BreatherProtocol.markers.collect { |m| if(m == "\n") { "\"\\n\"" } { m.quote } }.join(", "),
	BreatherMirror.valueNames.collect { |n| n.asString.quote }.join(", "),
	BreatherProtocol.styles.collect { |n| n.asString.quote }.join(", "), BreatherProtocol.defaultStyle.asString.quote,
	BreathVariation.defaultSeed, BreathVariation.maxSeed,
	BreathParams.presets.keys.asArray.sort.collect { |n| n.asString.quote }.join(", "), BreatherFormat.describe
).postln;
0.exit;
)
