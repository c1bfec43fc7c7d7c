// SPDX-License-Identifier: Apache-2.0
/// @file BenchTable.h
/// @brief The bench's output: markdown tables that print as they fill, or one JSON object.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <deque>
#include <string>
#include <utility>
#include <vector>

namespace spindrift::bench {

/// One table cell: its markdown text and its JSON value (a number where the cell holds one).
struct Cell {
    std::string text;
    nlohmann::json value;
    Cell(const char* s) : text(s), value(text) {}
    Cell(std::string s) : text(std::move(s)), value(text) {}
};

/// @a v as printf's @a format shows it in markdown, unrounded in JSON.
inline Cell num(double v, const char* format)
{
    char text[64];
    std::snprintf(text, sizeof(text), format, v);
    Cell c(text);
    c.value = v;
    return c;
}

inline Cell integer(uint64_t v)
{
    Cell c(std::to_string(v));
    c.value = v;
    return c;
}

/// A markdown table that can also be written as JSON. With @a live set each row prints as it
/// is added (the heading when the Report starts it), so a long bench shows its progress.
struct Table {
    std::string title; ///< without the "## "
    std::vector<std::string> columns;
    std::vector<std::vector<Cell>> rows;
    std::FILE* live = nullptr;

    void add(std::vector<Cell> row)
    {
        if (live) {
            printRow(live, row);
            std::fflush(live);
        }
        rows.push_back(std::move(row));
    }
    void printHead(std::FILE* f) const
    {
        std::fprintf(f, "## %s\n\n|", title.c_str());
        for (const std::string& c : columns) std::fprintf(f, " %s |", c.c_str());
        std::fprintf(f, "\n|");
        for (size_t i = 0; i < columns.size(); ++i) std::fprintf(f, "---|");
        std::fprintf(f, "\n");
    }
    static void printRow(std::FILE* f, const std::vector<Cell>& row)
    {
        std::fprintf(f, "|");
        for (const Cell& c : row) {
            if (c.text.empty()) std::fputs(" |", f);
            else std::fprintf(f, " %s |", c.text.c_str());
        }
        std::fprintf(f, "\n");
    }
    nlohmann::json toJson() const
    {
        nlohmann::json all = nlohmann::json::array();
        for (const auto& row : rows) {
            nlohmann::json values = nlohmann::json::array();
            for (const Cell& c : row) values.push_back(c.value);
            all.push_back(std::move(values));
        }
        return {{"title", title}, {"columns", columns}, {"rows", all}};
    }
};

/// The bench's tables: markdown on @a out as they fill, or with --json one object at the end
/// and nothing else on @a out (a line per case goes to stderr instead).
class Report {
public:
    Report(std::FILE* out, bool json) : mOut(out), mJson(json) {}

    /// Start a table; in markdown its heading prints now, its rows as they are added.
    Table& table(std::string title, std::vector<std::string> columns)
    {
        Table& t = mTables.emplace_back();
        t.title = std::move(title);
        t.columns = std::move(columns);
        if (!mJson) {
            if (mTables.size() > 1) std::fprintf(mOut, "\n");
            t.printHead(mOut);
            std::fflush(mOut);
            t.live = mOut;
        }
        return t;
    }
    void progress(const std::string& what) const
    {
        if (mJson) std::fprintf(stderr, "bench: %s\n", what.c_str());
    }
    /// JSON: every table, plus the keys put in @a extra.
    void finish() const
    {
        if (!mJson) return;
        nlohmann::json j = extra;
        j["tables"] = nlohmann::json::array();
        for (const Table& t : mTables) j["tables"].push_back(t.toJson());
        std::fprintf(mOut, "%s\n", j.dump(2).c_str());
        std::fflush(mOut);
    }

    nlohmann::json extra = nlohmann::json::object(); ///< keys beside "tables" in the JSON

private:
    std::FILE* mOut;
    bool mJson;
    std::deque<Table> mTables; ///< a deque: the references table() hands out stay valid
};

} // namespace spindrift::bench
