// Phone sets mapped to ARPAbet (upper case, no stress digits; pauses as "sil"):
// docs/formats/phonesets.md has the tables. Learning and alignment work in ARPAbet.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace facemo {

enum class PhoneSet { kArpabet, kFestivalRadio, kTimit, kSampa, kMocha };
const char* PhoneSetName(PhoneSet s);  // "arpabet", "festival", "timit", "sampa", "mocha"
std::optional<PhoneSet> PhoneSetFromName(const std::string& name);
std::vector<std::string> PhoneSetNames();  // every name PhoneSetFromName takes (for --help)

// The ARPAbet phone of `phone` in set `s`; nullopt if the table has no entry. ARPAbet input is
// normalized (stress digits dropped, upper case; "sp", "pau", "SIL" -> "sil").
std::optional<std::string> ToArpabet(PhoneSet s, const std::string& phone);

// Whether a label is a pause as aligners and labellers spell it: "", "sil" (any case, "sil0"),
// "sp", "pau", "#", "h#", "<sil>", "spn", "breath", "brth", "noise", "_".
bool IsPauseLabel(const std::string& label);

// Broad class of an ARPAbet phone: "vowel", "stop", "fricative", "affricate", "nasal",
// "approximant", "pause" ("sil"), or "other".
const char* ArpabetClass(const std::string& phone);

}  // namespace facemo
