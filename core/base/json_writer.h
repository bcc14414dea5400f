// A small writer of JSON text for the programs' --json outputs: keys keep their insertion
// order, numbers are written so that they read back exactly, strings are escaped.
#ifndef ASTROCONV_CORE_BASE_JSON_WRITER_H_
#define ASTROCONV_CORE_BASE_JSON_WRITER_H_

#include <cstdint>
#include <string>
#include <string_view>

namespace astroconv {

class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  // The key of the next value inside an object.
  JsonWriter& Key(std::string_view key);
  JsonWriter& String(std::string_view value);
  JsonWriter& Int(std::int64_t value);
  JsonWriter& UInt(std::uint64_t value);
  // Non-finite numbers are written as null (JSON has no NaN).
  JsonWriter& Double(double value);
  JsonWriter& Bool(bool value);
  JsonWriter& Null();
  // Inserts already-formed JSON text as a value.
  JsonWriter& Raw(std::string_view json);

  const std::string& str() const { return out_; }

 private:
  void Separate();

  std::string out_;
  bool need_comma_ = false;
  bool after_key_ = false;
};

std::string JsonEscape(std::string_view s);
// The shortest decimal text that reads back as exactly `value` (finite values only).
std::string JsonNumber(double value);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_JSON_WRITER_H_
