#include "certificate/pdf_canvas.hpp"

#include <algorithm>

namespace fogrig::certificate::pdf_detail {

namespace {

constexpr double kBottom = kPageHeight - kMargin - 14.0;  // above the footer line

}  // namespace

Canvas::Canvas(cairo_t* cr, std::function<void(Canvas&, int, int)> header, double body_top, int total_pages)
    : cr_(cr), header_(std::move(header)), body_top_(body_top), total_(total_pages) {}

void Canvas::new_page() {
  if (page_ > 0) cairo_show_page(cr_);
  ++page_;
  y_ = body_top_;
  const Font f = font_;
  const double s = size_;
  header_(*this, page_, total_);
  set_font(f, s);
}

void Canvas::ensure(double height) {
  if (page_ == 0 || y_ + height > kBottom) new_page();
}

void Canvas::finish() {
  if (page_ > 0) cairo_show_page(cr_);
}

void Canvas::set_font(Font f, double size) {
  font_ = f;
  size_ = size;
  cairo_select_font_face(cr_, f == Font::mono ? "DejaVu Sans Mono" : "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         f == Font::bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr_, size);
}

double Canvas::text_width(const std::string& s) {
  cairo_text_extents_t ext;
  cairo_text_extents(cr_, s.c_str(), &ext);
  return ext.x_advance;
}

void Canvas::text_at(double x, double baseline, const std::string& s) {
  cairo_move_to(cr_, x, baseline);
  cairo_show_text(cr_, s.c_str());
}

std::vector<std::string> Canvas::wrap(const std::string& s, double width, Font f, double size) {
  set_font(f, size);
  std::vector<std::string> lines;
  std::string line;
  std::size_t i = 0;
  while (i <= s.size()) {
    std::size_t j = s.find(' ', i);
    if (j == std::string::npos) j = s.size();
    std::string word = s.substr(i, j - i);
    i = j + 1;
    std::string candidate = line.empty() ? word : line + " " + word;
    if (text_width(candidate) <= width) {
      line = std::move(candidate);
      continue;
    }
    if (!line.empty()) lines.push_back(line);
    line.clear();
    // A word wider than the line: cut it (at UTF-8 character starts).
    while (text_width(word) > width && word.size() > 1) {
      std::size_t cut = word.size();
      while (cut > 1 && text_width(word.substr(0, cut)) > width) {
        --cut;
        while (cut > 1 && (static_cast<unsigned char>(word[cut]) & 0xC0) == 0x80) --cut;
      }
      lines.push_back(word.substr(0, cut));
      word.erase(0, cut);
    }
    line = word;
  }
  if (!line.empty() || lines.empty()) lines.push_back(line);
  return lines;
}

void Canvas::paragraph(const std::string& s, Font f, double size, double gap_after) {
  const auto lines = wrap(s, kContentWidth, f, size);
  const double lh = size * 1.3;
  for (const auto& l : lines) {
    ensure(lh);
    set_font(f, size);
    cairo_set_source_rgb(cr_, 0.07, 0.07, 0.07);
    text_at(kMargin, y_ + size, l);
    y_ += lh;
  }
  y_ += gap_after;
}

void Canvas::heading(const std::string& s) {
  ensure(40);  // a heading is not left alone at the foot of a page
  y_ += 6;
  set_font(Font::bold, 11);
  cairo_set_source_rgb(cr_, 0, 0, 0);
  text_at(kMargin, y_ + 11, s);
  y_ += 15;
  cairo_set_line_width(cr_, 0.6);
  cairo_set_source_rgb(cr_, 0.55, 0.55, 0.55);
  cairo_move_to(cr_, kMargin, y_);
  cairo_line_to(cr_, kMargin + kContentWidth, y_);
  cairo_stroke(cr_);
  y_ += 5;
}

void Canvas::table(const std::vector<Column>& cols, const std::vector<std::vector<std::string>>& rows,
                   double size) {
  const double pad = 2.5, lh = size * 1.3;
  auto draw_row = [&](const std::vector<std::string>& cells, bool head) {
    std::vector<std::vector<std::string>> wrapped(cols.size());
    std::size_t n = 1;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const Font f = head ? Font::bold : cols[c].font;
      wrapped[c] = wrap(c < cells.size() ? cells[c] : "", cols[c].width - 2 * pad, f, size);
      n = std::max(n, wrapped[c].size());
    }
    const double h = static_cast<double>(n) * lh + 2 * pad;
    if (head) {
      cairo_set_source_rgb(cr_, 0.92, 0.92, 0.92);
      cairo_rectangle(cr_, kMargin, y_, kContentWidth, h);
      cairo_fill(cr_);
    }
    double x = kMargin;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      set_font(head ? Font::bold : cols[c].font, size);
      cairo_set_source_rgb(cr_, 0.07, 0.07, 0.07);
      for (std::size_t l = 0; l < wrapped[c].size(); ++l) {
        const double tx =
            cols[c].right && !head ? x + cols[c].width - pad - text_width(wrapped[c][l]) : x + pad;
        text_at(tx, y_ + pad + size + static_cast<double>(l) * lh, wrapped[c][l]);
      }
      cairo_set_source_rgb(cr_, 0.7, 0.7, 0.7);
      cairo_set_line_width(cr_, 0.4);
      cairo_rectangle(cr_, x, y_, cols[c].width, h);
      cairo_stroke(cr_);
      x += cols[c].width;
    }
    y_ += h;
    return h;
  };
  std::vector<std::string> titles;
  for (const auto& c : cols) titles.push_back(c.title);
  // Height of a row without drawing it: wrap only.
  auto row_height = [&](const std::vector<std::string>& cells, bool head) {
    std::size_t n = 1;
    for (std::size_t c = 0; c < cols.size(); ++c)
      n = std::max(n, wrap(c < cells.size() ? cells[c] : "", cols[c].width - 2 * pad,
                           head ? Font::bold : cols[c].font, size)
                          .size());
    return static_cast<double>(n) * lh + 2 * pad;
  };
  const double head_h = row_height(titles, true);
  ensure(head_h + (rows.empty() ? 0 : row_height(rows.front(), false)));
  int page = page_;
  draw_row(titles, true);
  for (const auto& r : rows) {
    ensure(row_height(r, false));
    if (page_ != page) {
      page = page_;
      draw_row(titles, true);
    }
    draw_row(r, false);
  }
  y_ += 6;
}

}  // namespace fogrig::certificate::pdf_detail
