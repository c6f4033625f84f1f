// Internal to the certificate's PDF (pdf.cpp): an A4 cairo page cursor with a running header,
// wrapped text and paginated tables. Not a public API.
//
// A document is drawn twice (pdf.cpp): first to count the pages (total_pages unknown, 0), then
// for real with the count, so every header can say "page i of n". Both passes draw to a cairo
// PDF surface so the text measures the same. Units: PDF points (1/72 in), y grows downwards.
#pragma once

#include <cairo.h>

#include <functional>
#include <string>
#include <vector>

namespace fogrig::certificate::pdf_detail {

inline constexpr double kPageWidth = 595.276;  // A4, 210 mm
inline constexpr double kPageHeight = 841.89;  // 297 mm
inline constexpr double kMargin = 42.0;        // ≈ 15 mm
inline constexpr double kContentWidth = kPageWidth - 2 * kMargin;

enum class Font { regular, bold, mono };

struct Column {
  std::string title;
  double width = 0;           // points
  bool right = false;         // right-aligned (numbers)
  Font font = Font::regular;  // of the cells
};

class Canvas {
 public:
  // `header` draws the running header of a page (page number 1-based, total or 0 when unknown);
  // the body starts at `body_top`.
  Canvas(cairo_t* cr, std::function<void(Canvas&, int page, int total)> header, double body_top,
         int total_pages);

  cairo_t* cr() const { return cr_; }
  int page() const { return page_; }
  double y() const { return y_; }
  void advance(double dy) { y_ += dy; }
  // Starts a new page when less than `height` is left.
  void ensure(double height);
  void new_page();
  void finish();  // ends the last page

  void set_font(Font f, double size);
  double text_width(const std::string& s);
  // Draws s with its baseline at (x, baseline) in the current font.
  void text_at(double x, double baseline, const std::string& s);
  // Greedy word wrap to `width` in the given font (words longer than a line are cut).
  std::vector<std::string> wrap(const std::string& s, double width, Font f, double size);
  // A paragraph at the cursor, wrapped to the content width; moves the cursor below it.
  void paragraph(const std::string& s, Font f = Font::regular, double size = 9.0, double gap_after = 4.0);
  void heading(const std::string& s);
  // A table at the cursor: the header row is repeated on each page the table runs onto.
  void table(const std::vector<Column>& cols, const std::vector<std::vector<std::string>>& rows,
             double size = 7.5);

 private:
  cairo_t* cr_;
  std::function<void(Canvas&, int, int)> header_;
  double body_top_;
  int total_;
  int page_ = 0;
  double y_ = 0;
  Font font_ = Font::regular;
  double size_ = 9.0;
};

}  // namespace fogrig::certificate::pdf_detail
