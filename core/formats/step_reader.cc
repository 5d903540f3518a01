#include "core/formats/step_reader.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>

namespace rebarcell::formats {
namespace {

bool IsUpper(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; }
bool IsKeywordChar(char c) { return IsUpper(c) || (c >= '0' && c <= '9') || c == '-'; }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

std::string Upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return u;
}

// Characters that need attention while skipping over an entity body.
constexpr std::array<bool, 256> MakeSpecial() {
  std::array<bool, 256> t{};
  for (unsigned char c : {'\'', '"', '(', ')', '/', ';', '\n'}) t[c] = true;
  return t;
}
constexpr std::array<bool, 256> kSpecial = MakeSpecial();

// Skips a quoted token starting at s[i] == quote; returns the index after the closing quote or
// npos when the file ends first. Doubled quotes inside '...' are escapes. Counts newlines.
std::size_t SkipQuoted(std::string_view s, std::size_t i, char quote, std::uint32_t* lines) {
  ++i;
  while (i < s.size()) {
    const char c = s[i];
    if (c == quote) {
      if (quote == '\'' && i + 1 < s.size() && s[i + 1] == '\'') {
        i += 2;
        continue;
      }
      return i + 1;
    }
    if (c == '\n' && lines) ++*lines;
    ++i;
  }
  return std::string_view::npos;
}

// Skips a /* comment */ starting at s[i]; npos when unterminated.
std::size_t SkipComment(std::string_view s, std::size_t i, std::uint32_t* lines) {
  i += 2;
  while (i + 1 < s.size()) {
    if (s[i] == '*' && s[i + 1] == '/') return i + 2;
    if (s[i] == '\n' && lines) ++*lines;
    ++i;
  }
  return std::string_view::npos;
}

// Finds the ')' matching the '(' at s[open]; npos on error with *error set.
std::size_t MatchParen(std::string_view s, std::size_t open, std::string* error) {
  int depth = 0;
  std::size_t i = open;
  while (i < s.size()) {
    const char c = s[i];
    if (c == '\'' || c == '"') {
      i = SkipQuoted(s, i, c, nullptr);
      if (i == std::string_view::npos) {
        if (error) *error = "unterminated string";
        return i;
      }
      continue;
    }
    if (c == '/' && i + 1 < s.size() && s[i + 1] == '*') {
      i = SkipComment(s, i, nullptr);
      if (i == std::string_view::npos) {
        if (error) *error = "unterminated comment";
        return i;
      }
      continue;
    }
    if (c == '(') {
      if (++depth > kStepMaxNesting) {
        if (error) *error = "lists nested deeper than " + std::to_string(kStepMaxNesting);
        return std::string_view::npos;
      }
    } else if (c == ')') {
      if (--depth == 0) return i;
    }
    ++i;
  }
  if (error) *error = "unbalanced parentheses";
  return std::string_view::npos;
}

std::size_t SkipSpace(std::string_view s, std::size_t i) {
  while (i < s.size()) {
    if (IsSpace(s[i])) {
      ++i;
    } else if (s[i] == '/' && i + 1 < s.size() && s[i + 1] == '*') {
      const std::size_t j = SkipComment(s, i, nullptr);
      if (j == std::string_view::npos) return s.size();
      i = j;
    } else {
      break;
    }
  }
  return i;
}

void AppendUtf8(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out.push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

bool SplitStepValues(std::string_view s, std::vector<StepValue>& out, std::string* error) {
  out.clear();
  std::size_t i = SkipSpace(s, 0);
  if (i >= s.size()) return true;  // empty list
  while (true) {
    i = SkipSpace(s, i);
    if (i >= s.size()) {
      if (error) *error = "missing value after ','";
      return false;
    }
    const std::size_t start = i;
    const char c = s[i];
    StepKind kind;
    if (c == '$') {
      kind = StepKind::kNull;
      ++i;
    } else if (c == '*') {
      kind = StepKind::kDerived;
      ++i;
    } else if (c == '#') {
      kind = StepKind::kRef;
      ++i;
      while (i < s.size() && IsDigit(s[i])) ++i;
      if (i == start + 1) {
        if (error) *error = "'#' without a number";
        return false;
      }
    } else if (c == '\'' || c == '"') {
      kind = c == '\'' ? StepKind::kString : StepKind::kBinary;
      i = SkipQuoted(s, i, c, nullptr);
      if (i == std::string_view::npos) {
        if (error) *error = "unterminated string";
        return false;
      }
    } else if (c == '.') {
      kind = StepKind::kEnum;
      ++i;
      while (i < s.size() && IsKeywordChar(s[i])) ++i;
      if (i >= s.size() || s[i] != '.') {
        if (error) *error = "malformed enumeration";
        return false;
      }
      ++i;
    } else if (IsDigit(c) || c == '+' || c == '-') {
      ++i;
      bool real = false;
      while (i < s.size() && (IsDigit(s[i]) || s[i] == '.' || s[i] == 'E' || s[i] == 'e' ||
                              ((s[i] == '+' || s[i] == '-') && (s[i - 1] == 'E' || s[i - 1] == 'e')))) {
        if (!IsDigit(s[i])) real = true;
        ++i;
      }
      kind = real ? StepKind::kReal : StepKind::kInteger;
    } else if (c == '(') {
      kind = StepKind::kList;
      const std::size_t close = MatchParen(s, i, error);
      if (close == std::string_view::npos) return false;
      i = close + 1;
    } else if (IsUpper(c)) {
      kind = StepKind::kTyped;
      while (i < s.size() && IsKeywordChar(s[i])) ++i;
      i = SkipSpace(s, i);
      if (i >= s.size() || s[i] != '(') {
        if (error) *error = "typed value without '('";
        return false;
      }
      const std::size_t close = MatchParen(s, i, error);
      if (close == std::string_view::npos) return false;
      i = close + 1;
    } else {
      if (error) *error = std::string("unexpected character '") + c + "'";
      return false;
    }
    out.emplace_back(kind, s.substr(start, i - start));
    i = SkipSpace(s, i);
    if (i >= s.size()) return true;
    if (s[i] != ',') {
      if (error) *error = std::string("expected ',' but found '") + s[i] + "'";
      return false;
    }
    ++i;
  }
}

std::optional<double> StepValue::AsNumber() const {
  if (kind_ != StepKind::kInteger && kind_ != StepKind::kReal) return std::nullopt;
  std::string_view t = text_;
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  double v = 0.0;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::int64_t> StepValue::AsInteger() const {
  if (kind_ != StepKind::kInteger) return std::nullopt;
  std::string_view t = text_;
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  std::int64_t v = 0;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size()) return std::nullopt;
  return v;
}

std::optional<std::uint64_t> StepValue::AsRef() const {
  if (kind_ != StepKind::kRef) return std::nullopt;
  std::uint64_t v = 0;
  const auto r = std::from_chars(text_.data() + 1, text_.data() + text_.size(), v);
  if (r.ec != std::errc() || r.ptr != text_.data() + text_.size()) return std::nullopt;
  return v;
}

std::optional<std::string_view> StepValue::AsEnum() const {
  if (kind_ != StepKind::kEnum || text_.size() < 2) return std::nullopt;
  return text_.substr(1, text_.size() - 2);
}

std::optional<bool> StepValue::AsBool() const {
  const auto e = AsEnum();
  if (!e) return std::nullopt;
  if (*e == "T" || *e == "TRUE") return true;
  if (*e == "F" || *e == "FALSE") return false;
  return std::nullopt;
}

std::optional<std::string> StepValue::AsString() const {
  if (kind_ != StepKind::kString || text_.size() < 2) return std::nullopt;
  const std::string_view s = text_.substr(1, text_.size() - 2);
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const char c = s[i];
    if (c == '\'' && i + 1 < s.size() && s[i + 1] == '\'') {
      out.push_back('\'');
      i += 2;
    } else if (c == '\\' && i + 1 < s.size()) {
      const char d = s[i + 1];
      if (d == '\\') {
        out.push_back('\\');
        i += 2;
      } else if (d == 'X' && i + 2 < s.size() && s[i + 2] == '\\') {
        // \X\hh: one ISO 8859-1 character.
        if (i + 4 < s.size() && HexValue(s[i + 3]) >= 0 && HexValue(s[i + 4]) >= 0) {
          AppendUtf8(out, static_cast<std::uint32_t>(HexValue(s[i + 3]) * 16 + HexValue(s[i + 4])));
          i += 5;
        } else {
          out.push_back(c);
          ++i;
        }
      } else if (d == 'X' && i + 3 < s.size() && (s[i + 2] == '2' || s[i + 2] == '4') &&
                 s[i + 3] == '\\') {
        // \X2\hhhh...\X0\ (UTF-16 units) or \X4\hhhhhhhh...\X0\ (UTF-32).
        const int width = s[i + 2] == '2' ? 4 : 8;
        std::size_t j = i + 4;
        std::uint32_t pending_high = 0;
        while (j + static_cast<std::size_t>(width) <= s.size() && s[j] != '\\') {
          std::uint32_t cp = 0;
          bool ok = true;
          for (int k = 0; k < width; ++k) {
            const int h = HexValue(s[j + static_cast<std::size_t>(k)]);
            if (h < 0) ok = false;
            cp = cp * 16 + static_cast<std::uint32_t>(std::max(h, 0));
          }
          if (!ok) break;
          j += static_cast<std::size_t>(width);
          if (cp >= 0xD800 && cp < 0xDC00) {
            pending_high = cp;
            continue;
          }
          if (cp >= 0xDC00 && cp < 0xE000 && pending_high) {
            cp = 0x10000 + ((pending_high - 0xD800) << 10) + (cp - 0xDC00);
            pending_high = 0;
          }
          if (cp > 0x10FFFF) cp = 0xFFFD;
          AppendUtf8(out, cp);
        }
        if (s.substr(j, 4) == "\\X0\\") j += 4;
        i = j;
      } else if (d == 'S' && i + 3 < s.size() && s[i + 2] == '\\') {
        AppendUtf8(out, static_cast<unsigned char>(s[i + 3]) + 128u);
        i += 4;
      } else if (d == 'P' && i + 3 < s.size() && s[i + 3] == '\\') {
        i += 4;  // code page switch: ignored (assume ISO 8859-1)
      } else {
        out.push_back(c);
        ++i;
      }
    } else {
      out.push_back(c);
      ++i;
    }
  }
  return out;
}

std::string_view StepValue::type_name() const {
  if (kind_ != StepKind::kTyped) return {};
  std::size_t i = 0;
  while (i < text_.size() && IsKeywordChar(text_[i])) ++i;
  return text_.substr(0, i);
}

std::optional<StepValue> StepValue::TypedInner() const {
  if (kind_ != StepKind::kTyped) return std::nullopt;
  const std::size_t open = text_.find('(');
  if (open == std::string_view::npos || text_.back() != ')') return std::nullopt;
  std::vector<StepValue> v;
  if (!SplitStepValues(text_.substr(open + 1, text_.size() - open - 2), v, nullptr) || v.size() != 1) {
    return std::nullopt;
  }
  return v[0];
}

bool StepValue::Items(std::vector<StepValue>& out, std::string* error) const {
  if (kind_ != StepKind::kList) {
    if (error) *error = "expected a list";
    return false;
  }
  return SplitStepValues(text_.substr(1, text_.size() - 2), out, error);
}

// ---------------------------------------------------------------------------------------------

class StepParser {
 public:
  StepParser(std::string_view s, std::vector<Problem>& problems, const StepParseOptions& options)
      : s_(s), problems_(problems), options_(options) {}

  StepFile Run() {
    f_.byte_size_ = s_.size();
    f_.type_names_.push_back("(complex)");
    // IFC instances average well over 40 bytes: reserve once instead of growing.
    f_.entities_.reserve(s_.size() / 40 + 16);
    ParseAll();
    FinishIndex();
    if (suppressed_ > 0) {
      problems_.push_back({Severity::kError, "",
                           std::to_string(suppressed_) + " more problems not listed (limit " +
                               std::to_string(options_.max_problems) + ")"});
    }
    return std::move(f_);
  }

 private:
  void Report(Severity sev, std::uint32_t line, std::string message, std::string entity = {}) {
    if (recorded_ >= options_.max_problems) {
      ++suppressed_;
      return;
    }
    ++recorded_;
    std::string where = "line " + std::to_string(line);
    if (!entity.empty()) where += ", " + entity;
    problems_.push_back({sev, std::move(where), std::move(message)});
  }

  // Skips blanks and comments, counting lines. False at end of input.
  bool Blank() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == '\n') {
        ++line_;
        ++i_;
      } else if (IsSpace(c)) {
        ++i_;
      } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '*') {
        const std::uint32_t l0 = line_;
        const std::size_t j = SkipComment(s_, i_, &line_);
        if (j == std::string_view::npos) {
          Report(Severity::kError, l0, "comment not closed before the end of the file");
          i_ = s_.size();
          return false;
        }
        i_ = j;
      } else {
        return true;
      }
    }
    return false;
  }

  std::string_view Keyword() {
    const std::size_t start = i_;
    while (i_ < s_.size() && IsKeywordChar(s_[i_])) ++i_;
    return s_.substr(start, i_ - start);
  }

  bool Expect(char c) {
    if (!Blank() || s_[i_] != c) return false;
    ++i_;
    return true;
  }

  // Skips to just after the next ';' outside strings and comments (error recovery).
  void SkipStatement() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == ';') {
        ++i_;
        return;
      }
      if (c == '\n') {
        ++line_;
      } else if (c == '\'') {
        const std::size_t j = SkipQuoted(s_, i_, c, &line_);
        if (j == std::string_view::npos) {
          i_ = s_.size();
          return;
        }
        i_ = j;
        continue;
      }
      ++i_;
    }
  }

  // Scans from the '(' at i_ to its matching ')'. Returns the inner text, or nullopt at the end
  // of the input or on a ';' inside the parentheses (with a problem reported).
  std::optional<std::string_view> Body(std::uint32_t start_line, const std::string& who) {
    const std::size_t open = i_;
    int depth = 0;
    bool too_deep = false;
    while (i_ < s_.size()) {
      const unsigned char c = static_cast<unsigned char>(s_[i_]);
      if (!kSpecial[c]) {
        ++i_;
        continue;
      }
      switch (c) {
        case '\n':
          ++line_;
          ++i_;
          break;
        case '\'':
        case '"': {
          const std::size_t j = SkipQuoted(s_, i_, static_cast<char>(c), &line_);
          if (j == std::string_view::npos) {
            Report(Severity::kError, start_line,
                   "file ends inside a string: the file is truncated", who);
            i_ = s_.size();
            return std::nullopt;
          }
          i_ = j;
          break;
        }
        case '/':
          if (i_ + 1 < s_.size() && s_[i_ + 1] == '*') {
            const std::size_t j = SkipComment(s_, i_, &line_);
            if (j == std::string_view::npos) {
              Report(Severity::kError, start_line, "file ends inside a comment", who);
              i_ = s_.size();
              return std::nullopt;
            }
            i_ = j;
          } else {
            ++i_;
          }
          break;
        case '(':
          if (++depth > kStepMaxNesting) too_deep = true;
          ++i_;
          break;
        case ')':
          ++i_;
          if (--depth == 0) {
            if (too_deep) {
              Report(Severity::kError, start_line,
                     "lists nested deeper than " + std::to_string(kStepMaxNesting), who);
              return std::nullopt;
            }
            return s_.substr(open + 1, i_ - open - 2);
          }
          break;
        case ';':
          Report(Severity::kError, start_line,
                 "';' inside the parentheses: unbalanced parentheses", who);
          return std::nullopt;  // i_ stays on the ';' so that recovery resumes after it
        default:
          ++i_;
      }
    }
    Report(Severity::kError, start_line,
           "file ends before the closing ')': the file is truncated", who);
    return std::nullopt;
  }

  void ParseAll() {
    if (!Blank() || Keyword() != "ISO-10303-21" || !Expect(';')) {
      Report(Severity::kError, line_,
             "not a STEP physical file: it must start with 'ISO-10303-21;'");
      return;
    }
    bool seen_data = false;
    while (Blank()) {
      const std::uint32_t l = line_;
      const std::string_view kw = Keyword();
      if (kw == "HEADER") {
        if (!Expect(';')) Report(Severity::kError, l, "expected ';' after HEADER");
        Header();
      } else if (kw == "DATA") {
        // DATA; or DATA(name, (schemas)); (edition 3)
        if (Blank() && s_[i_] == '(') {
          const std::string who = "DATA";
          if (!Body(l, who)) return;
        }
        if (!Expect(';')) Report(Severity::kError, l, "expected ';' after DATA");
        seen_data = true;
        if (!Data()) return;
      } else if (kw == "END-ISO-10303-21") {
        if (!Expect(';')) Report(Severity::kError, l, "expected ';' after END-ISO-10303-21");
        f_.complete_ = seen_data;
        if (!seen_data) Report(Severity::kError, l, "the file has no DATA section");
        return;
      } else {
        Report(Severity::kError, l,
               kw.empty() ? std::string("unexpected character '") + s_[i_] + "'"
                          : "unexpected '" + std::string(kw) + "' between sections");
        if (kw.empty()) ++i_;
        SkipStatement();
      }
    }
    Report(Severity::kError, line_,
           "file ends without 'END-ISO-10303-21;': the file is truncated");
  }

  void Header() {
    while (Blank()) {
      const std::uint32_t l = line_;
      const std::string_view kw = Keyword();
      if (kw == "ENDSEC") {
        if (!Expect(';')) Report(Severity::kError, l, "expected ';' after ENDSEC");
        return;
      }
      if (kw.empty() || !Blank() || s_[i_] != '(') {
        Report(Severity::kError, l, "malformed header entry");
        if (kw.empty() && i_ < s_.size()) ++i_;
        SkipStatement();
        continue;
      }
      const std::string who(kw);
      const auto body = Body(l, who);
      if (!body) return;
      if (!Expect(';')) Report(Severity::kError, l, "expected ';' after " + who);
      std::vector<StepValue> v;
      std::string err;
      if (!SplitStepValues(*body, v, &err)) {
        Report(Severity::kError, l, who + ": " + err);
        continue;
      }
      auto str = [&](std::size_t k) {
        return k < v.size() ? v[k].AsString().value_or("") : std::string();
      };
      auto strings = [&](std::size_t k) {
        std::vector<std::string> out;
        std::vector<StepValue> items;
        if (k < v.size() && v[k].Items(items)) {
          for (const auto& it : items) {
            if (auto x = it.AsString()) out.push_back(*x);
          }
        }
        return out;
      };
      if (kw == "FILE_SCHEMA") {
        f_.schemas_ = strings(0);
      } else if (kw == "FILE_NAME") {
        f_.file_name_ = str(0);
        f_.preprocessor_version_ = str(4);
        f_.originating_system_ = str(5);
      } else if (kw == "FILE_DESCRIPTION") {
        f_.descriptions_ = strings(0);
      }
    }
    Report(Severity::kError, line_, "file ends inside the HEADER section: the file is truncated");
  }

  std::uint32_t TypeId(std::string_view name) {
    const auto it = raw_types_.find(name);
    if (it != raw_types_.end()) return it->second;
    std::string up = Upper(name);
    auto [jt, inserted] = f_.type_by_name_.try_emplace(up, static_cast<std::uint32_t>(f_.type_names_.size()));
    if (inserted) f_.type_names_.push_back(std::move(up));
    raw_types_.emplace(name, jt->second);
    return jt->second;
  }

  // Returns false when the input ended.
  bool Data() {
    while (Blank()) {
      const std::uint32_t l = line_;
      const char c = s_[i_];
      if (c != '#') {
        const std::string_view kw = Keyword();
        if (kw == "ENDSEC") {
          if (!Expect(';')) Report(Severity::kError, l, "expected ';' after ENDSEC");
          return true;
        }
        Report(Severity::kError, l,
               kw.empty() ? std::string("expected '#id=' but found '") +
                                (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126
                                     ? std::string("byte ") + std::to_string(static_cast<unsigned char>(c))
                                     : std::string(1, c)) +
                                "'"
                          : "expected '#id=' but found '" + std::string(kw.substr(0, 40)) + "'");
        if (kw.empty()) ++i_;
        SkipStatement();
        continue;
      }
      ++i_;
      const std::size_t num_start = i_;
      while (i_ < s_.size() && IsDigit(s_[i_])) ++i_;
      std::uint64_t id = 0;
      const auto r = std::from_chars(s_.data() + num_start, s_.data() + i_, id);
      if (num_start == i_ || r.ec != std::errc()) {
        Report(Severity::kError, l, "malformed instance name after '#'");
        SkipStatement();
        continue;
      }
      if (!Expect('=')) {
        Report(Severity::kError, l, "expected '=' after #" + std::to_string(id));
        SkipStatement();
        continue;
      }
      if (!Blank()) break;
      StepEntity e;
      e.id = id;
      e.line = l;
      std::string who = "#" + std::to_string(id);
      if (s_[i_] == '(') {
        e.type = StepFile::kComplexType;
        const auto body = Body(l, who);
        if (!body) {
          if (i_ >= s_.size()) return false;
          SkipStatement();
          continue;
        }
        e.args = *body;
      } else {
        const std::string_view name = Keyword();
        if (name.empty() || !IsUpper(name.front())) {
          Report(Severity::kError, l, "expected an entity type name", who);
          SkipStatement();
          continue;
        }
        e.type = TypeId(name);
        who += " " + f_.type_names_[e.type];
        if (!Blank() || s_[i_] != '(') {
          if (i_ >= s_.size()) {
            Report(Severity::kError, l, "file ends inside the instance: the file is truncated", who);
            return false;
          }
          Report(Severity::kError, l, "expected '(' after the type name", who);
          SkipStatement();
          continue;
        }
        const auto body = Body(l, who);
        if (!body) {
          if (i_ >= s_.size()) return false;
          SkipStatement();
          continue;
        }
        e.args = *body;
      }
      if (!Expect(';')) {
        if (i_ >= s_.size()) {
          Report(Severity::kError, l, "file ends before ';': the file is truncated", who);
          f_.entities_.push_back(e);
          return false;
        }
        Report(Severity::kError, l, "expected ';' after the instance", who);
        SkipStatement();
      }
      f_.entities_.push_back(e);
    }
    Report(Severity::kError, line_, "file ends inside the DATA section: the file is truncated");
    return false;
  }

  void FinishIndex() {
    auto& ents = f_.entities_;
    std::uint64_t max_id = 0;
    for (const auto& e : ents) max_id = std::max(max_id, e.id);
    const bool dense = max_id < 4 * static_cast<std::uint64_t>(ents.size()) + 1024;
    std::vector<std::uint32_t> dup;  // indices of later duplicates
    if (dense) {
      f_.dense_.assign(static_cast<std::size_t>(max_id) + 1, std::numeric_limits<std::uint32_t>::max());
      for (std::size_t k = 0; k < ents.size(); ++k) {
        auto& slot = f_.dense_[static_cast<std::size_t>(ents[k].id)];
        if (slot != std::numeric_limits<std::uint32_t>::max()) {
          dup.push_back(static_cast<std::uint32_t>(k));
        } else {
          slot = static_cast<std::uint32_t>(k);
        }
      }
    } else {
      f_.sparse_.reserve(ents.size());
      for (std::size_t k = 0; k < ents.size(); ++k) {
        f_.sparse_.emplace_back(ents[k].id, static_cast<std::uint32_t>(k));
      }
      std::stable_sort(f_.sparse_.begin(), f_.sparse_.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
      std::vector<std::pair<std::uint64_t, std::uint32_t>> unique;
      unique.reserve(f_.sparse_.size());
      for (const auto& p : f_.sparse_) {
        if (!unique.empty() && unique.back().first == p.first) {
          dup.push_back(p.second);
        } else {
          unique.push_back(p);
        }
      }
      f_.sparse_ = std::move(unique);
    }
    std::sort(dup.begin(), dup.end());
    for (const std::uint32_t k : dup) {
      Report(Severity::kError, ents[k].line,
             "instance name #" + std::to_string(ents[k].id) +
                 " is used twice; the first definition is kept",
             "#" + std::to_string(ents[k].id) + " " + f_.type_names_[ents[k].type]);
    }
  }

  std::string_view s_;
  std::vector<Problem>& problems_;
  const StepParseOptions& options_;
  StepFile f_;
  std::size_t i_ = 0;
  std::uint32_t line_ = 1;
  std::size_t recorded_ = 0;
  std::size_t suppressed_ = 0;
  std::unordered_map<std::string_view, std::uint32_t> raw_types_;
};

StepFile StepFile::Parse(std::string_view bytes, std::vector<Problem>& problems,
                         const StepParseOptions& options) {
  StepParser p(bytes, problems, options);
  return p.Run();
}

const StepEntity* StepFile::Find(std::uint64_t id) const {
  if (!dense_.empty()) {
    if (id >= dense_.size()) return nullptr;
    const std::uint32_t k = dense_[static_cast<std::size_t>(id)];
    return k == std::numeric_limits<std::uint32_t>::max() ? nullptr : &entities_[k];
  }
  const auto it = std::lower_bound(sparse_.begin(), sparse_.end(), id,
                                   [](const auto& p, std::uint64_t v) { return p.first < v; });
  if (it == sparse_.end() || it->first != id) return nullptr;
  return &entities_[it->second];
}

std::optional<std::uint32_t> StepFile::TypeIndex(std::string_view upper_name) const {
  const auto it = type_by_name_.find(std::string(upper_name));
  if (it == type_by_name_.end()) return std::nullopt;
  return it->second;
}

bool StepFile::IsType(const StepEntity& e, std::string_view upper_name) const {
  return type_names_[e.type] == upper_name;
}

std::vector<const StepEntity*> StepFile::OfType(std::string_view upper_name) const {
  std::vector<const StepEntity*> out;
  const auto t = TypeIndex(upper_name);
  if (!t) return out;
  for (const auto& e : entities_) {
    if (e.type == *t) out.push_back(&e);
  }
  return out;
}

bool StepFile::Attributes(const StepEntity& e, std::vector<StepValue>& out, std::string* error) const {
  if (e.type == kComplexType) {
    if (error) *error = "complex entity instances are not supported here";
    return false;
  }
  return SplitStepValues(e.args, out, error);
}

std::string StepFile::Where(const StepEntity& e) const {
  return "line " + std::to_string(e.line) + ", #" + std::to_string(e.id) + " " + type_names_[e.type];
}

}  // namespace rebarcell::formats
