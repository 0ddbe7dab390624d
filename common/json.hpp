#pragma once
// Minimal JSON text helpers for the summary files the programs write (summary.json, run.json,
// calibration.json): escaping of strings (RFC 8259 §7).
#include <cstdio>
#include <string>

namespace pulvis {

/// S with ", \ and control characters escaped, without surrounding quotes.
inline std::string json_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (unsigned char ch : s) {
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (ch < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", ch);
          out += buf;
        } else {
          out += static_cast<char>(ch);
        }
    }
  }
  return out;
}

/// S as a quoted JSON string. (Appended, not `"\"" + x + "\""`: GCC 12 warns falsely on that.)
inline std::string json_string(const std::string& s) {
  std::string out(1, '"');
  out.append(json_escape(s));
  out.push_back('"');
  return out;
}

}  // namespace pulvis
