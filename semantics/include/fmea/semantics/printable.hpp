// Text from input files and command lines, made safe to show in a message or on a terminal.
//
// Error messages quote what they refuse (a CSV cell, a JSON id, an argument). Quoted raw, an
// ESC or BEL byte in it reaches the user's terminal, which runs it as a control sequence (colours,
// a cleared screen, a changed window title). printable() shows such bytes as escapes instead;
// every front end prints its errors through it (cli/src/main.cpp, learn_main.cpp).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace fmea::semantics {

// `text` with every byte a terminal could act on written as an escape: C0 controls and DEL as
// \xNN (line feeds and tabs kept, so that a message of several lines stays one), the C1
// controls U+0080..U+009F likewise as \u0080..\u009F, and bytes that are not UTF-8 as \xNN.
// Valid UTF-8 text otherwise comes out unchanged.
std::string printable(std::string_view text);

// The offset of the first byte of `text` that does not start a valid UTF-8 sequence (overlong
// forms, surrogates and code points beyond U+10FFFF are invalid), or nothing when all is UTF-8.
std::optional<std::size_t> first_invalid_utf8(std::string_view text);

// Text with &, <, >, " and ' escaped for HTML (the report page, the episode animations).
std::string html_escape(std::string_view text);

}  // namespace fmea::semantics
