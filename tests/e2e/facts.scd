// For tests/python/test_protocol_sc.py: prints the facts the class library shares with the
// sidecar, as one JSON line after "FACTS ", and exits.
(
var low = BreathParams.new.lowLevel;
// The rest as BreatherJSON writes it (sorted keys, strings escaped), spliced in below.
var more = BreatherJSON.write((
	sidecarDefaultPort: BreatherSidecar.defaultPort,
	defaultFrameRate: BreatherRig.defaultFrameRate, maxFrameRate: BreatherRig.maxFrameRate,
	timelineHeader: BreatherRender.timelineHeader, framesTsvColumns: BreatherRender.framesTsvColumns,
	infoText: BreatherRender.infoText(BreatherRig.defaultFrameRate),
	lungTop: BreathPlanner.volumeRange[1], maxOnset: BreathPlanner.maxOnset, maxDebt: BreathPlanner.maxDebt,
	sentenceBreaks: BreathPlanner.sentenceBreaks,
	answerGap: BreatherConversation.answerGap, breathBelowSpeech: BreathPlanner.breathBelowSpeech,
	neuralVoice: BreatherProtocol.neuralVoice, neuralByDefault: BreatherProtocol.neuralByDefault,
	visemes: BreatherProtocol.visemes,
	mouthTrackChannels: BreatherRig.mouthTrackChannels,
	// The scope's shades of the inspiration and the speech, as red, green, blue (the plot's colours).
	scopeShades: [\inspiration, \expiration].collect { |state|
		BreatherScope.shades[BreatherProtocol.stateCode(state)].asArray.keep(3) },
	// The default tables, complete, for the mirror's end-to-end tests of the mouth's shapes.
	tables: (blend: BreatherMapping.table(\blend, \default), parameters: BreatherMapping.table(\parameters, \default),
		arkit: BreatherMapping.table(\values, \arkit)),
	// The default voice's rule, asked of both sides (test_protocol_sc: VOICE_CASES).
	voicesFor: [["", ""], ["", "en"], ["", "EN_us"], ["", "en-gb"], ["", "de"], ["de", "en"], ["piper:x", "fr"]]
		.collect { |pair| BreatherProtocol.voiceFor(*pair) }
)).drop(1).drop(-1);
("FACTS {\"protocol\": %, \"version\": %, \"urgencyFactor\": %, \"defaultLengthUtterance\": %, "
	"\"secondsPerSyllable\": %, \"defaultRate\": %, \"markers\": [%], \"valueNames\": [%], \"styles\": [%], \"defaultStyle\": %, \"defaultSeed\": %, \"maxSeed\": %, \"presets\": [%], \"mirror\": %, %}").format(
	BreatherProtocol.describe, Breather.version.quote, BreathParams.urgencyFactor,
	low[\lengthUtterance].asStringPrec(17), BreathPlanner.secondsPerSyllable, BreathPlanner.defaultRate,
	BreatherProtocol.markers.collect { |m| if(m == "\n") { "\"\\n\"" } { m.quote } }.join(", "),
	BreatherMirror.valueNames.collect { |n| n.asString.quote }.join(", "),
	BreatherProtocol.styles.collect { |n| n.asString.quote }.join(", "), BreatherProtocol.defaultStyle.asString.quote,
	BreathVariation.defaultSeed, BreathVariation.maxSeed,
	BreathParams.presets.keys.asArray.sort.collect { |n| n.asString.quote }.join(", "), BreatherFormat.describe, more
).postln;
0.exit;
)
