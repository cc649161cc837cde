#include "core/phonesets.h"

#include "core/labels.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

TEST(PhoneSets, TablesMapToArpabet) {
  EXPECT_EQ(ToArpabet(PhoneSet::kArpabet, "AH0"), "AH");
  EXPECT_EQ(ToArpabet(PhoneSet::kArpabet, "sp"), "sil");
  EXPECT_EQ(ToArpabet(PhoneSet::kFestivalRadio, "ax"), "AH");
  EXPECT_EQ(ToArpabet(PhoneSet::kFestivalRadio, "pau"), "sil");
  EXPECT_EQ(ToArpabet(PhoneSet::kFestivalRadio, "dh"), "DH");
  EXPECT_EQ(ToArpabet(PhoneSet::kTimit, "bcl"), "sil");  // closures fold into silence
  EXPECT_EQ(ToArpabet(PhoneSet::kTimit, "ix"), "IH");
  EXPECT_EQ(ToArpabet(PhoneSet::kSampa, "tS"), "CH");
  EXPECT_EQ(ToArpabet(PhoneSet::kSampa, "T"), "TH");  // SAMPA is case-sensitive: T is theta
  EXPECT_EQ(ToArpabet(PhoneSet::kSampa, "t"), "T");
  EXPECT_FALSE(ToArpabet(PhoneSet::kSampa, "XX").has_value());
  EXPECT_FALSE(ToArpabet(PhoneSet::kArpabet, "QQ").has_value());
  EXPECT_EQ(PhoneSetFromName("timit"), PhoneSet::kTimit);
}

TEST(PhoneSets, PausesAsAlignersAndLabellersSpellThem) {
  for (const char* l : {"", "sil", "SIL", "sil0", "sp", "SP", "pau", "#", "h#", "<sil>", "spn",
                        "breath", "noise", "_"})
    EXPECT_TRUE(IsPauseLabel(l)) << l;
  for (const char* l : {"S", "s", "AA1", "P", "silence_is_not", "b"})
    EXPECT_FALSE(IsPauseLabel(l)) << l;
  EXPECT_EQ(ToArpabet(PhoneSet::kArpabet, "SIL"), "sil");
}

// Every label of the real MOCHA and Haskins files maps.
TEST(PhoneSetsReal, MochaAndHaskinsLabelsMap) {
  FACEMO_REQUIRE_SHARED(mocha, "ema/mocha-fsew0/fsew0_001.lab");
  FACEMO_REQUIRE_SHARED(haskins, "ema/haskins-f01/F01_B01_S01_R01_N.phones.lab");
  std::string arpabet;
  for (const auto& l : ReadLabelFile(mocha)) {
    const auto a = ToArpabet(PhoneSet::kMocha, l.label);
    ASSERT_TRUE(a.has_value()) << l.label;
    if (*a != "sil") arpabet += *a + " ";
  }
  EXPECT_EQ(arpabet, "DH IH S W AH Z IY Z IY F AH R AH S ");  // "This was easy for us"
  for (const auto& l : ReadLabelFile(haskins))
    EXPECT_TRUE(ToArpabet(PhoneSet::kArpabet, l.label).has_value()) << l.label;
}

}  // namespace
}  // namespace facemo
