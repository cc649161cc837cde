// facemo-align: the dictionary and transcript handling, boundary evaluation and corrections on
// constructed cases, and the aligner itself against known phone times: held-out performer
// sentences (Festival's own segment times) and real speech with published labels.
#include "preprocess/align.h"
#include "preprocess/align_stage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/error.h"
#include "core/labels.h"
#include "core/media.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "core/textgrid.h"
#include "preprocess/align_eval.h"
#include "preprocess/boundary_corrections.h"
#include "preprocess/lexicon.h"
#include "tests/support/testing.h"

namespace facemo::preprocess {
namespace {

using facemo::testing::ScratchDir;

bool AlignerAvailable() {
  return std::filesystem::exists(Lexicon::DefaultPath()) &&
         std::filesystem::exists(AlignOptions{}.model_dir / "mdef");
}

#define REQUIRE_ALIGNER()                                                              \
  if (!AlignerAvailable()) {                                                           \
    GTEST_SKIP() << "pocketsphinx-en-us is not installed (./facemo deps installs it)"; \
  }

Aligner& SharedAligner() {
  static Aligner aligner(Lexicon::Read(Lexicon::DefaultPath()), AlignOptions{});
  return aligner;
}

TEST(Lexicon, ReadsThePocketsphinxDictionaryWithAlternates) {
  REQUIRE_ALIGNER();
  const Lexicon lex = Lexicon::Read(Lexicon::DefaultPath());
  EXPECT_GT(lex.size(), 100000u);
  const auto read = lex.Find("read");
  ASSERT_EQ(read.size(), 2u);  // "read" and "read(2)"
  EXPECT_EQ(read[0], (Pronunciation{"R", "EH", "D"}));
  EXPECT_EQ(read[1], (Pronunciation{"R", "IY", "D"}));
  EXPECT_TRUE(lex.Find("zorbly").empty());
}

TEST(Lexicon, BadEntryNamesFileAndLine) {
  ScratchDir dir;
  const auto path = dir.path() / "bad.dict";
  std::ofstream(path) << "good G UH D\n# comment\nbad B QQ D\n";
  const Lexicon lex = Lexicon::Read(path);
  EXPECT_EQ(lex.Find("good"), (std::vector<Pronunciation>{{"G", "UH", "D"}}));
  try {
    lex.Find("bad");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = FormatErrorChain(e);
    EXPECT_NE(m.find("bad.dict"), std::string::npos) << m;
    EXPECT_NE(m.find("line 3"), std::string::npos) << m;
    EXPECT_NE(m.find("QQ"), std::string::npos) << m;
  }
}

TEST(Transcript, SplitsWordsAndRefusesDigits) {
  EXPECT_EQ(
      TranscriptWords("The birch canoe, slid -- on \"the\" smooth-planks."),
      (std::vector<std::string>{"the", "birch", "canoe", "slid", "on", "the", "smooth", "planks"}));
  EXPECT_EQ(TranscriptWords("I'm here's 'quoted'"),
            (std::vector<std::string>{"i'm", "here's", "quoted'"}));
  EXPECT_THROW(TranscriptWords("call 911"), Error);
  EXPECT_THROW(TranscriptWords(" ... "), Error);
}

TEST(LetterToSound, FestivalPronouncesUnknownWords) {
  if (!ProgramAvailable("festival")) GTEST_SKIP() << "festival is not installed";
  const auto p = FestivalPronunciations({"zorbly", "hello"});
  EXPECT_EQ(p.at("zorbly"), (Pronunciation{"Z", "AO", "R", "B", "L", "IY"}));
  EXPECT_EQ(p.at("hello"), (Pronunciation{"HH", "AH", "L", "OW"}));
}

TEST(Evaluate, MatchesSequencesAcrossAnInsertedPauseAndASubstitution) {
  // Reference: sil DH AH B ER sil; hypothesis shifted by known amounts, with a pause inserted
  // between AH and B and ER heard as R.
  const std::vector<TimedLabel> ref = {{0.0, 0.2, "sil"}, {0.2, 0.25, "DH"}, {0.25, 0.3, "AH"},
                                       {0.3, 0.4, "B"},   {0.4, 0.5, "ER"},  {0.5, 0.7, "sil"}};
  const std::vector<TimedLabel> hyp = {{0.0, 0.21, "sil"},  {0.21, 0.25, "DH"}, {0.25, 0.29, "AH"},
                                       {0.29, 0.32, "sil"}, {0.32, 0.4, "B"},   {0.4, 0.53, "R"},
                                       {0.53, 0.7, "sil"}};
  const auto e = EvaluateBoundaries(ref, hyp);
  EXPECT_EQ(e.reference_phones, 4);
  EXPECT_EQ(e.substitutions, 1);
  EXPECT_EQ(e.deletions + e.insertions, 0);  // pauses are not phones
  EXPECT_DOUBLE_EQ(e.phone_error_rate, 0.25);
  // Starts of DH, AH, B, ER and the end of ER (a pause follows): +10, 0, +20, 0, +30 ms.
  ASSERT_EQ(e.errors_s.size(), 5u);
  const double expected[] = {0.01, 0.0, 0.02, 0.0, 0.03};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(e.errors_s[i], expected[i], 1e-9) << i;
  EXPECT_NEAR(e.mean_abs_ms, 12.0, 1e-9);
  EXPECT_NEAR(e.median_abs_ms, 10.0, 1e-9);
  EXPECT_NEAR(e.within_10ms, 0.6, 1e-9);
  EXPECT_NEAR(e.within_25ms, 0.8, 1e-9);
  EXPECT_EQ(e.boundaries[2].left, "sil");  // B follows the inserted pause in the hypothesis
  EXPECT_EQ(e.boundaries[2].right, "B");
}

TEST(Evaluate, ReadsTimitAndMochaLabelsThroughTheirPhoneSets) {
  FACEMO_REQUIRE_SHARED(lab, "ema/mocha-fsew0/fsew0_001.lab");
  const auto phones = ReadPhones({lab, LabelFormat::kAuto, "phones", PhoneSet::kMocha});
  std::vector<std::string> labels;
  for (const auto& p : phones) labels.push_back(p.label);
  // sil breath sil dh i s w @ z ii z iy f @ r uh s sil: breath is a pause, pauses merge.
  ASSERT_GE(labels.size(), 10u);
  EXPECT_EQ(labels[0], "sil");
  EXPECT_EQ(labels[1], "DH");
  EXPECT_EQ(labels[2], "IH");
  EXPECT_EQ(labels.back(), "sil");
}

TEST(BoundaryCorrections, LearnsClassBiasesAndRoundTrips) {
  // Vowel->stop boundaries late by 20 ms, stop->vowel early by 10 ms, plus zero-mean noise.
  std::vector<BoundaryError> b;
  for (int i = 0; i < 200; ++i) {
    const double noise = ((i % 5) - 2) * 0.002;
    b.push_back({"AA", i % 2 ? "T" : "K", 0.020 + noise});
    b.push_back({i % 2 ? "P" : "D", "IY", -0.010 + noise});
  }
  const auto c = BoundaryCorrections::Train(b);
  EXPECT_NEAR(c.Offset("AA", "T"), 0.020, 0.001);
  EXPECT_NEAR(c.Offset("EH", "G"), 0.020, 0.002);  // an unseen pair of the same classes
  EXPECT_NEAR(c.Offset("B", "UW"), -0.010, 0.002);
  EXPECT_NEAR(c.Offset("M", "N"), 0.005, 0.001);  // unseen classes: the global mean
  ScratchDir dir;
  c.Write(dir.path() / "c.tsv", "test");
  const auto r = BoundaryCorrections::Read(dir.path() / "c.tsv");
  for (auto [l, rr] : {std::pair{"AA", "T"}, {"EH", "G"}, {"B", "UW"}, {"M", "N"}}) {
    EXPECT_NEAR(r.Offset(l, rr), c.Offset(l, rr), 1e-6) << l << " " << rr;
  }
  std::ofstream(dir.path() / "bad.tsv") << "# facemo-boundary-corrections 1\nclass\tvowel\n";
  EXPECT_THROW(BoundaryCorrections::Read(dir.path() / "bad.tsv"), Error);
  // A count beyond what an int holds (a fuzz finding: it was cast regardless) or not whole.
  for (const char* count : {"6750800000", "2.5", "-1", "nan"}) {
    std::ofstream(dir.path() / "big.tsv")
        << "# facemo-boundary-corrections 1\nclass\tvowel\tstop\t5.0\t" << count << "\n";
    try {
      BoundaryCorrections::Read(dir.path() / "big.tsv");
      ADD_FAILURE() << count << " was read";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("big.tsv"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("a whole number"), std::string::npos) << e.what();
    }
  }
}

// Held-out Festival sentences (performer sentences 51-58, not among the 1-20 the shipped
// corrections were learned on): boundaries against Festival's own segment times.
TEST(Aligner, HeldOutFestivalSentencesWithinTwentyMilliseconds) {
  REQUIRE_ALIGNER();
  const std::filesystem::path session = FACEMO_ALIGN_HELDOUT;
  ASSERT_TRUE(std::filesystem::exists(session)) << "made by the align_heldout_setup test";
  AlignOptions o;
  o.corrections = BoundaryCorrections::FestivalTablePath();
  Aligner corrected(Lexicon::Read(Lexicon::DefaultPath()), o);
  BoundaryEvaluation plain, fixed;
  for (const auto& t : ListTakeFolders(session)) {
    const Take take = ReadTakeFolder(t);
    const auto words = TranscriptWords(take.manifest.sentence);
    const auto audio = DecodeAudio(t / "take.wav", 16000);
    const auto ref = ReadPhones({t / "truth/phones.lab"});
    auto labels = [](const Alignment& a) {
      std::vector<TimedLabel> out;
      for (const auto& p : a.phones) out.push_back({p.start_s, p.end_s, p.label});
      return out;
    };
    const Alignment a = SharedAligner().Align(audio.samples, words);
    EXPECT_FALSE(a.low_confidence) << t;
    plain.Add(EvaluateBoundaries(ref, labels(a)));
    fixed.Add(EvaluateBoundaries(ref, labels(corrected.Align(audio.samples, words))));
  }
  plain.Finish();
  fixed.Finish();
  // Measured on sentences 41-70 (3181 boundaries): without corrections 76.8 % within 20 ms,
  // mean 14.3 ms; corrected (one grid, the default) 88.7 %, 10.3 ms. Eight sentences vary by a
  // few percent.
  EXPECT_GT(plain.within_20ms, 0.68);
  EXPECT_GE(fixed.within_20ms, 0.85) << fixed.mean_abs_ms << " ms mean";
  EXPECT_LT(fixed.mean_abs_ms, 12.0);
  EXPECT_LT(fixed.phone_error_rate, 0.05);
  EXPECT_GT(fixed.errors_s.size(), 150u);
}

TEST(Aligner, HaskinsAndMochaAgainstTheirLabels) {
  REQUIRE_ALIGNER();
  FACEMO_REQUIRE_SHARED(haskins, "ema/haskins-f01/F01_B01_S01_R01_N.wav");
  FACEMO_REQUIRE_SHARED(mocha, "ema/mocha-fsew0/fsew0_001.wav");
  auto run = [](const std::filesystem::path& wav, const std::string& text, const PhoneFile& ref) {
    const auto a = SharedAligner().Align(DecodeAudio(wav, 16000).samples, TranscriptWords(text));
    std::vector<TimedLabel> hyp;
    for (const auto& p : a.phones) hyp.push_back({p.start_s, p.end_s, p.label});
    return EvaluateBoundaries(ReadPhones(ref), hyp);
  };
  auto lab = haskins;
  lab.replace_extension(".phones.lab");
  // Measured: Haskins 78.6 % within 20 ms (12.8 ms mean) against its machine labels on a 10 ms
  // grid; MOCHA 80.0 % (10.6 ms; 12 of 15 boundaries) against its hand labels.
  const auto h = run(haskins, "The birch canoe slid on the smooth planks.", {lab});
  EXPECT_GE(h.within_20ms, 0.65);
  EXPECT_LT(h.mean_abs_ms, 18.0);
  EXPECT_EQ(h.phone_error_rate, 0.0);
  auto mlab = mocha;
  mlab.replace_extension(".lab");
  const auto m =
      run(mocha, "This was easy for us.", {mlab, LabelFormat::kAuto, "phones", PhoneSet::kMocha});
  EXPECT_GE(m.within_20ms, 0.75);
  EXPECT_LT(m.mean_abs_ms, 15.0);
}

TEST(Aligner, LongNoisyRealRecordingAligns) {
  REQUIRE_ALIGNER();
  FACEMO_REQUIRE_SHARED(wav, "align/mfa-tests/cold_corpus.wav");
  std::ifstream in(facemo::testing::SharedData("align/mfa-tests/cold_corpus.lab"));
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const auto words = TranscriptWords(text);
  const auto a = SharedAligner().Align(DecodeAudio(wav, 16000).samples, words);
  EXPECT_EQ(a.words.size(), words.size());
  for (size_t i = 1; i < a.phones.size(); ++i) {
    EXPECT_GE(a.phones[i].start_s, a.phones[i - 1].start_s + 0.0099);
    EXPECT_DOUBLE_EQ(a.phones[i].start_s, a.phones[i - 1].end_s);
  }
  EXPECT_NEAR(a.phones.back().end_s, 25.7175625, 1e-6);
}

TEST(Aligner, BadInputGivesClearErrors) {
  REQUIRE_ALIGNER();
  auto& aligner = SharedAligner();
  const std::vector<std::string> words = {"the", "birch", "canoe"};
  try {
    aligner.Align({}, words);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no samples"), std::string::npos) << e.what();
  }
  try {
    aligner.Align(std::vector<float>(1600, 0.0f), words);  // 0.1 s for 10 phones
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot hold"), std::string::npos) << e.what();
  }
  // A transcript that is not what is said.
  const std::filesystem::path session = FACEMO_ALIGN_HELDOUT;
  const auto takes = ListTakeFolders(session);
  ASSERT_FALSE(takes.empty());
  const auto audio = DecodeAudio(takes[0] / "take.wav", 16000);
  EXPECT_THROW(aligner.Align(audio.samples, TranscriptWords("Glue the sheet to the dark blue "
                                                            "background and mail it today.")),
               Error);
}

TEST(AlignTool, AlignsATakeIntoADerivedTakeAndEvaluates) {
  REQUIRE_ALIGNER();
  const std::filesystem::path session = FACEMO_ALIGN_HELDOUT;
  const auto take = ListTakeFolders(session).at(0);
  ScratchDir dir;
  const auto out = dir.path() / "aligned";
  auto r = facemo::testing::RunFacemo(
      "align", {"--take", take.string(), "-o", out.string(), "--corrections", "festival", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Take t = ReadTakeFolder(out);  // checksums verified
  EXPECT_EQ(t.attachments.at("phones"), "phones.lab");
  const auto grid = ReadTextGrid(out / "alignment.TextGrid");
  ASSERT_NE(grid.Find("words"), nullptr);
  ASSERT_NE(grid.Find("phones"), nullptr);
  r = facemo::testing::RunFacemo(
      "align", {"--evaluate", "--reference", (take / "truth/phones.lab").string(), "--hypothesis",
                (out / "alignment.TextGrid").string(), "--json", "--plot",
                (dir.path() / "errors.png").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"within_20ms\""), std::string::npos);
  if (ProgramAvailable("gnuplot")) {
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "errors.png"));
  }
  // Nothing is overwritten; a missing transcript names the field.
  r = facemo::testing::RunFacemo("align", {"--take", take.string(), "-o", out.string(), "-q"});
  EXPECT_NE(r.exit_code, 0);
  r = facemo::testing::RunFacemo("align",
                                 {(take / "take.wav").string(), "-o", (dir.path() / "x").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--text"), std::string::npos) << r.err;
}

TEST(AlignStage, AlignsASessionInProcessAndChecksItsOptions) {
  REQUIRE_ALIGNER();
  const std::filesystem::path session = FACEMO_ALIGN_HELDOUT;
  ScratchDir dir;
  AlignStageOptions o;
  o.session = session, o.out = dir.path() / "aligned", o.corrections = "festival";
  const AlignSummary s = RunAlign(o, Progress::Silent());
  const auto takes = ListTakeFolders(session);
  ASSERT_EQ(s.outputs.size(), takes.size());
  // The first derived take's phones against the synthetic performer's truth: within 30 ms on
  // average (the held-out sentences pooled are within 20 ms, HeldOutFestivalSentences...; one
  // sentence of a dozen phones varies more).
  AlignEvalOptions e;
  e.reference = takes.front() / "truth/phones.lab";
  e.hypothesis = s.outputs.front() / "phones.lab";
  const BoundaryEvaluation b = RunAlignEvaluation(e);
  EXPECT_GT(b.reference_phones, 10);
  EXPECT_LT(b.mean_abs_ms, 30.0);
  // The options name what is wrong before anything runs.
  AlignStageOptions bad;
  EXPECT_THROW(bad.Check(), UsageError);  // no input
  bad.audio = takes.front() / "take.wav", bad.out = dir.path() / "x";
  try {
    bad.Check();
    FAIL() << "audio without a transcript accepted";
  } catch (const UsageError& err) {
    EXPECT_NE(std::string(err.what()).find("--text"), std::string::npos) << err.what();
  }
  bad.audio.clear(), bad.session = session, bad.text = "words";
  EXPECT_THROW(bad.Check(), UsageError);  // a session's takes have their own sentences
  e.reference_format = "praat";
  EXPECT_THROW(e.Check(), UsageError);
  // Nothing is overwritten, and that is known before any take is aligned: with only the last
  // take's output already there, no other take is written either.
  EXPECT_THROW(RunAlign(o, Progress::Silent()), Error);
  AlignStageOptions again = o;
  again.out = dir.path() / "again";
  std::filesystem::create_directories(again.out / takes.back().filename());
  std::filesystem::copy_file(s.outputs.back() / "take.json",
                             again.out / takes.back().filename() / "take.json");
  EXPECT_THROW(RunAlign(again, Progress::Silent()), Error);
  EXPECT_FALSE(std::filesystem::exists(again.out / takes.front().filename()));
}

}  // namespace
}  // namespace facemo::preprocess
