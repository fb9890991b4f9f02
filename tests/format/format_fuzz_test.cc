// Bounded, seeded fuzzing of every reader: mutated CSV/JSON texts, random and mutated chunk
// bytes, mutated serialized ChunkPayloads. Each input must be rejected cleanly (the right status
// code, a message naming the file) or give a result that satisfies the format's invariants.
#include <google/protobuf/stubs/logging.h>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "storage/format/chunk_codec.h"
#include "storage/format/proto_convert.h"
#include "storage/format/session_dir.h"
#include "tests/format/imu_testdata.h"

namespace ambulo::storage::format {
namespace {

class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(seed) {}

  std::size_t Below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng_() % n); }

  std::string Mutate(std::string s, const std::vector<std::string>& corpus) {
    static const std::string kAlphabet = ",\n\r.-+eE0123456789 naifxX:\"{}[]\t";
    static const char* kTokens[] = {"nan", "inf", "-inf", "1e999", "-0", "1e-46", "", ",", "\n",
                                    "0x1p3", "+-1", "1.5.5", "\"", "null", "[]", "{}", "Head",
                                    "aa:bb:cc:dd:ee:ff", "tracked", "0.000000000000000000001"};
    const int rounds = 1 + static_cast<int>(Below(4));
    for (int r = 0; r < rounds; ++r) {
      const std::size_t pos = Below(s.size() + 1);
      switch (Below(9)) {
        case 0:  // overwrite a byte
          if (!s.empty()) s[Below(s.size())] = static_cast<char>(rng_());
          break;
        case 1:  // insert a structural character
          s.insert(pos, 1, kAlphabet[Below(kAlphabet.size())]);
          break;
        case 2:  // erase a range
          s.erase(pos, Below(16));
          break;
        case 3:  // duplicate a range
          s.insert(pos, s.substr(Below(s.size() + 1), Below(64)));
          break;
        case 4:  // truncate
          s.resize(pos);
          break;
        case 5:  // insert a token
          s.insert(pos, kTokens[Below(std::size(kTokens))]);
          break;
        case 6: {  // splice with another corpus entry
          const std::string& other = corpus[Below(corpus.size())];
          s = s.substr(0, pos) + other.substr(Below(other.size() + 1));
          break;
        }
        case 7:  // flip a bit
          if (!s.empty()) s[Below(s.size())] ^= static_cast<char>(1 << Below(8));
          break;
        default: {  // replace a cell (text between separators) with a token
          const std::size_t a = s.find_first_of(",\n", pos);
          if (a == std::string::npos) break;
          const std::size_t b = s.find_first_of(",\n", a + 1);
          s.replace(a + 1, (b == std::string::npos ? s.size() : b) - a - 1, kTokens[Below(std::size(kTokens))]);
          break;
        }
      }
    }
    return s;
  }

  std::string RandomBytes(std::size_t max_len) {
    std::string s(Below(max_len + 1), '\0');
    for (char& c : s) c = static_cast<char>(rng_());
    return s;
  }

 private:
  std::mt19937_64 rng_;
};

bool StartsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

template <typename T>
void ExpectRejectedCleanly(const motion::StatusOr<T>& r, const std::string& file, const std::string& input) {
  ASSERT_EQ(r.status().code(), motion::StatusCode::kInvalidArgument) << r.status().ToString();
  ASSERT_TRUE(StartsWith(r.status().message(), file)) << r.status().message() << "\ninput:\n" << input;
}

bool TimesOk(const std::vector<double>& t) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || (i > 0 && t[i] < t[i - 1])) return false;
  }
  return true;
}

bool AllFinite(const std::vector<float>& v) {
  for (float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

motion::ImuStream SmallImu(bool mag, bool quat) {
  motion::ImuStream imu;
  imu.layout = {mag, quat};
  for (int i = 0; i < 6; ++i) {
    imu.t.push_back(0.01 * i);
    for (int c = 0; c < 6 + (mag ? 3 : 0); ++c) imu.data.push_back(0.5f * static_cast<float>(c - i));
    if (quat) imu.data.insert(imu.data.end(), {0.6f, 0.8f, 0.0f, 0.0f});
  }
  return imu;
}

constexpr int kCsvInputs = 20000;  // each goes to all six CSV parsers
constexpr int kJsonInputs = 5000;
constexpr int kChunkInputs = 20000;
constexpr int kProtoInputs = 10000;

TEST(FormatFuzz, CsvReadersRejectCleanlyOrReturnValidData) {
  std::vector<std::string> corpus = {
      ImuCsvText(SmallImu(false, false)), ImuCsvText(SmallImu(true, false)), ImuCsvText(SmallImu(true, true)),
      "t,bssid,rssi_dbm\n0,aa:bb:cc:dd:ee:ff,-40\n0,00:11:22:33:44:55,-71.5\n10,aa:bb:cc:dd:ee:ff,-45\n",
      "t,peak_freq_hz,peak_energy,avg_power,total_energy\n0.128,440,1.5,0.25,3\n0.256,220,1,0.5,2\n",
      "t,joint,x,y,z,qw,qx,qy,qz,tracking,hand_state\n0,HandLeft,0.1,0.2,1.5,1,0,0,0,tracked,open\n"
      "0,Head,0,0.5,2,0.6,0.8,0,0,inferred,\n0.033,Head,0,0.5,2,1,0,0,0,not_tracked,\n",
      "t,x,y,z,confidence\n-1.5,0.1,0.2,0.3,0.9\n-1.49,0.1,0.2,0.3,0\n",
      "start,end,activity,context\n0,10,walking_normal,hallway\n10,20,sitting_straight,\n"};
  Mutator m(20261213);
  for (int i = 0; i < kCsvInputs; ++i) {
    const std::size_t which = static_cast<std::size_t>(i) % corpus.size();
    const std::string input = m.Mutate(corpus[which], corpus);
    // Every text goes to every parser: a wrong file is just another malformed input.
    {
      auto r = ParseImuCsv(input, "imu/x.csv");
      if (r.ok()) {
        ASSERT_EQ(r->data.size(), r->t.size() * static_cast<std::size_t>(r->layout.num_channels()));
        ASSERT_TRUE(TimesOk(r->t) && AllFinite(r->data)) << input;
        auto again = ParseImuCsv(ImuCsvText(*r), "imu/x.csv");
        ASSERT_TRUE(again.ok() && *again == *r) << input;
      } else {
        ExpectRejectedCleanly(r, "imu/x.csv:", input);
      }
    }
    {
      auto r = ParseWifiCsv(input);
      if (r.ok()) {
        for (const auto& w : *r) ASSERT_TRUE(std::isfinite(w.t) && std::isfinite(w.rssi_dbm) && w.bssid.size() == 17);
      } else {
        ExpectRejectedCleanly(r, "wifi.csv:", input);
      }
    }
    {
      auto r = ParseAudioCsv(input);
      if (r.ok()) {
        ASSERT_EQ(r->values.size(), r->t.size() * r->names.size());
        ASSERT_TRUE(TimesOk(r->t) && AllFinite(r->values));
      } else {
        ExpectRejectedCleanly(r, "audio.csv:", input);
      }
    }
    {
      auto r = ParseSkeletonCsv(input);
      if (r.ok()) {
        for (const auto& k : *r) ASSERT_TRUE(motion::IsKinectJoint(k.joint));
      } else {
        ExpectRejectedCleanly(r, "skeleton.csv:", input);
      }
    }
    {
      auto r = ParseHandCsv(input);
      if (r.ok()) {
        for (const auto& h : *r) ASSERT_TRUE(h.confidence >= 0 && h.confidence <= 1);
      } else {
        ExpectRejectedCleanly(r, "hand.csv:", input);
      }
    }
    {
      auto r = ParseLabelsCsv(input);
      if (r.ok()) {
        for (const auto& l : *r) ASSERT_TRUE(l.end >= l.start && !l.activity.empty());
      } else {
        ExpectRejectedCleanly(r, "labels.csv:", input);
      }
    }
  }
}

TEST(FormatFuzz, SessionJsonRejectsCleanlyOrReturnsValidMetadata) {
  motion::SessionMeta meta;
  meta.session_id = "0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11";
  meta.patient_id = "P0001";
  meta.start_time = "2026-12-01T08:00:00Z";
  meta.sensors = {{"right_wrist", "right_wrist", 100.0, "imu/right_wrist.csv"},
                  {"chest", "chest", 50.0, "imu/chest.csv"}};
  meta.has_camera = true;
  const std::vector<std::string> corpus = {SessionJsonText(meta)};
  Mutator m(7);
  for (int i = 0; i < kJsonInputs; ++i) {
    const std::string input = m.Mutate(corpus[0], corpus);
    auto r = ParseSessionJson(input);
    if (r.ok()) {
      ASSERT_FALSE(r->sensors.empty());
      for (const auto& s : r->sensors) ASSERT_TRUE(motion::IsValidLocation(s.location)) << input;
      auto again = ParseSessionJson(SessionJsonText(*r));
      ASSERT_TRUE(again.ok() && *again == *r) << input;
    } else {
      ExpectRejectedCleanly(r, "session.json", input);
    }
  }
}

void CheckDecoded(const std::string& bytes) {
  auto r = DecodeChunk(bytes);
  if (!r.ok()) {
    ASSERT_EQ(r.status().code(), motion::StatusCode::kDataLoss) << r.status().ToString();
    return;
  }
  // Whatever decodes must encode and decode again to the same payload.
  auto enc = EncodeChunk(*r);
  ASSERT_TRUE(enc.ok()) << enc.status().ToString();
  auto again = DecodeChunk(*enc);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  ASSERT_EQ(again->SerializeAsString(), r->SerializeAsString());
}

TEST(FormatFuzz, DecodeChunkNeverCrashesOnRandomOrMutatedBytes) {
  std::vector<std::string> corpus;
  for (int layout = 0; layout < 4; ++layout) {
    ambulo::v1::ChunkPayload p;
    *p.mutable_imu() = testdata::RealisticImuBlock(
        {.frames = 64, .seed = static_cast<std::uint64_t>(layout), .has_mag = (layout & 1) != 0,
         .has_quat = (layout & 2) != 0, .jitter = layout == 3});
    corpus.push_back(*EncodeChunk(p));
  }
  ambulo::v1::ChunkPayload w;
  w.mutable_wifi()->add_t(1);
  w.mutable_wifi()->add_bssid("aa:bb:cc:dd:ee:ff");
  w.mutable_wifi()->add_rssi_dbm(-50);
  corpus.push_back(*EncodeChunk(w));
  corpus.push_back(*EncodeChunk(ambulo::v1::ChunkPayload{}));
  Mutator m(99);
  for (int i = 0; i < kChunkInputs; ++i) {
    std::string input;
    switch (i % 3) {
      case 0:
        input = m.RandomBytes(300);
        if (input.size() >= 2 && i % 2 == 0) {  // past the header check, into zstd
          input[0] = 1;
          input[1] = static_cast<char>(1 + m.Below(2));
        }
        break;
      default:
        input = m.Mutate(corpus[m.Below(corpus.size())], corpus);
        break;
    }
    CheckDecoded(input);
    if (HasFailure()) return;
  }
}

TEST(FormatFuzz, MutatedProtobufPayloadsAreRejectedOrConvertCleanly) {
  std::vector<std::string> corpus;
  {
    ambulo::v1::ChunkPayload p;
    *p.mutable_imu() = testdata::RealisticImuBlock({.frames = 16, .has_mag = true});
    corpus.push_back(p.SerializeAsString());
    ambulo::v1::ChunkPayload s;
    auto* k = s.mutable_skeleton();
    k->add_t(0);
    k->add_joint("Head");
    for (float v : {0.f, 1.f, 2.f}) k->add_position(v);
    for (float v : {1.f, 0.f, 0.f, 0.f}) k->add_orientation(v);
    k->add_tracking(ambulo::v1::TRACKING_STATE_TRACKED);
    k->add_hand_state(ambulo::v1::HAND_STATE_NONE);
    corpus.push_back(s.SerializeAsString());
    ambulo::v1::ChunkPayload h;
    h.mutable_hand()->add_t(0);
    for (float v : {0.f, 1.f, 2.f}) h.mutable_hand()->add_position(v);
    h.mutable_hand()->add_confidence(1);
    corpus.push_back(h.SerializeAsString());
    ambulo::v1::ChunkPayload a;
    a.mutable_audio()->add_names("x");
    a.mutable_audio()->add_t(0);
    a.mutable_audio()->add_values(1);
    corpus.push_back(a.SerializeAsString());
  }
  google::protobuf::LogSilencer silence;  // invalid UTF-8 in strings is logged by the parser
  Mutator m(5);
  int parsed = 0;
  for (int i = 0; i < kProtoInputs; ++i) {
    const std::string input = m.Mutate(corpus[m.Below(corpus.size())], corpus);
    ambulo::v1::ChunkPayload p;
    if (!p.ParseFromString(input)) continue;
    ++parsed;
    motion::Status status;
    switch (p.data_case()) {
      case ambulo::v1::ChunkPayload::kImu: status = FromProto(p.imu(), "chest", 100).status(); break;
      case ambulo::v1::ChunkPayload::kWifi: status = FromProto(p.wifi()).status(); break;
      case ambulo::v1::ChunkPayload::kAudio: status = FromProto(p.audio()).status(); break;
      case ambulo::v1::ChunkPayload::kSkeleton: status = FromProto(p.skeleton()).status(); break;
      case ambulo::v1::ChunkPayload::kHand: status = FromProto(p.hand()).status(); break;
      default: break;
    }
    ASSERT_TRUE(status.ok() || status.code() == motion::StatusCode::kInvalidArgument) << status.ToString();
    // Any parsed payload survives the codec unchanged.
    auto enc = EncodeChunk(p);
    ASSERT_TRUE(enc.ok()) << enc.status().ToString();
    auto dec = DecodeChunk(*enc);
    ASSERT_TRUE(dec.ok()) << dec.status().ToString();
    ASSERT_EQ(dec->SerializeAsString(), p.SerializeAsString());
  }
  EXPECT_GT(parsed, kProtoInputs / 10);  // the mutator must exercise the converters, not just the parser
}

}  // namespace
}  // namespace ambulo::storage::format
