#include <cairo-pdf.h>
#include <cairo.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/DrawingWriter.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Path.h>

#include <cmath>
#include <cstdio>

namespace vdbhatch {

namespace {

/// Page coordinates in hundredths of a px: SVG paths hold differences of these rounded
/// values, so relative coordinates never accumulate rounding.
long centi(double v) { return std::lround(v * 100.0); }

void appendCenti(std::string& out, long v) {
    char buf[32];
    const long a = std::labs(v);
    if (a % 100 == 0)
        std::snprintf(buf, sizeof(buf), "%s%ld", v < 0 ? "-" : "", a / 100);
    else if (a % 10 == 0)
        std::snprintf(buf, sizeof(buf), "%s%ld.%ld", v < 0 ? "-" : "", a / 100, (a % 100) / 10);
    else
        std::snprintf(buf, sizeof(buf), "%s%ld.%02ld", v < 0 ? "-" : "", a / 100, a % 100);
    out += buf;
}

/// "M x y l dx dy dx dy ... [z]" for a polyline.
void appendPathData(std::string& d, const std::vector<openvdb::Vec2d>& points, bool close) {
    long px = 0, py = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const long x = centi(points[i][0]), y = centi(points[i][1]);
        if (i == 0) {
            d += 'M';
            appendCenti(d, x);
            d += ' ';
            appendCenti(d, y);
            d += 'l';
        } else {
            if (i > 1 && x - px >= 0) d += ' ';  // a minus sign separates by itself
            appendCenti(d, x - px);
            if (y - py >= 0) d += ' ';
            appendCenti(d, y - py);
        }
        px = x;
        py = y;
    }
    if (close) d += 'z';
}

std::string xmlEscape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                // Control characters are not allowed in XML 1.0; grid names may hold anything.
                if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n')
                    out += '?';
                else
                    out += c;
        }
    }
    return out;
}

std::string greyColour(float grey) {
    const int v = int(std::lround(std::clamp(grey, 0.f, 1.f) * 255.f));
    char buf[8];
    std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", v, v, v);
    return buf;
}

void writeSvg(std::ostream& out, const Drawing& d) {
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n"
        << "<svg xmlns=\"http://www.w3.org/2000/svg\" "
           "xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" version=\"1.1\" "
        << "width=\"" << d.width << "\" height=\"" << d.height << "\" viewBox=\"0 0 " << d.width
        << " " << d.height << "\">\n"
        << "<title>" << xmlEscape(d.title) << "</title>\n"
        << "<desc>vdb_hatch draw: ";
    for (const LineKindInfo& kind : lineKinds()) {
        out << (kind.kind == lineKinds().front().kind ? "" : ", ") << d.paths(kind.kind).size()
            << " " << kind.countNoun;
    }
    out << "</desc>\n";
    std::string data;
    for (const LineKindInfo& kind : lineKinds()) {
        const std::vector<DrawnPath>& paths = d.paths(kind.kind);
        out << "<g id=\"" << kind.layer << "\" inkscape:groupmode=\"layer\" inkscape:label=\""
            << kind.layer << "\" ";
        if (kind.toned) {
            out << "fill=\"#000000\" stroke=\"none\">\n";
        } else {
            const double w = paths.empty() ? 1.0 : paths.front().widths.front();
            out << "fill=\"none\" stroke=\"#000000\" stroke-width=\"" << w
                << "\" stroke-linecap=\"round\" stroke-linejoin=\"round\">\n";
        }
        for (const DrawnPath& p : paths) {
            data.clear();
            if (kind.toned) {
                for (const auto& ring : outlineRings(p)) appendPathData(data, ring, true);
            } else {
                appendPathData(data, p.page, p.closed);
            }
            out << "<path d=\"" << data << "\"";
            if (p.grey > 0.f)
                out << (kind.toned ? " fill=\"" : " stroke=\"") << greyColour(p.grey) << "\"";
            out << "/>\n";
        }
        out << "</g>\n";
    }
    out << "</svg>\n";
}

void cairoCheck(cairo_status_t status, const char* what) {
    if (status != CAIRO_STATUS_SUCCESS) {
        throw outputError(std::string("cannot write the ") + what + ": " +
                          cairo_status_to_string(status));
    }
}

cairo_status_t toStream(void* closure, const unsigned char* data, unsigned int length) {
    auto* out = static_cast<std::ostream*>(closure);
    out->write(reinterpret_cast<const char*>(data), length);
    return *out ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

void paint(cairo_t* cr, const Drawing& d) {
    cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    auto addPolyline = [&](const std::vector<openvdb::Vec2d>& pts, bool close) {
        for (std::size_t i = 0; i < pts.size(); ++i) {
            if (i == 0)
                cairo_move_to(cr, pts[i][0], pts[i][1]);
            else
                cairo_line_to(cr, pts[i][0], pts[i][1]);
        }
        if (close) cairo_close_path(cr);
    };
    for (const LineKindInfo& kind : lineKinds()) {
        for (const DrawnPath& p : d.paths(kind.kind)) {
            cairo_set_source_rgb(cr, p.grey, p.grey, p.grey);
            if (kind.toned) {
                for (const auto& ring : outlineRings(p)) addPolyline(ring, true);
                cairo_fill(cr);
            } else {
                addPolyline(p.page, p.closed);
                cairo_set_line_width(cr, p.widths.front());
                cairo_stroke(cr);
            }
        }
    }
}

void writeCairo(std::ostream& out, const Drawing& d, DrawingFormat format) {
    cairo_surface_t* surface =
        format == DrawingFormat::Pdf
            ? cairo_pdf_surface_create_for_stream(toStream, &out, d.width, d.height)
            : cairo_image_surface_create(CAIRO_FORMAT_RGB24, d.width, d.height);
    struct Release {
        cairo_surface_t* s;
        cairo_t* c = nullptr;
        ~Release() {
            if (c) cairo_destroy(c);
            cairo_surface_destroy(s);
        }
    } release{surface};
    cairoCheck(cairo_surface_status(surface), drawingFormatName(format));
    if (format == DrawingFormat::Pdf) {
        cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_TITLE, d.title.c_str());
        cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_CREATOR, "vdb_hatch draw");
    }
    cairo_t* cr = cairo_create(surface);
    release.c = cr;
    if (format == DrawingFormat::Png) {
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_paint(cr);
    }
    paint(cr, d);
    cairoCheck(cairo_status(cr), drawingFormatName(format));
    if (format == DrawingFormat::Pdf) {
        cairo_show_page(cr);
        cairo_surface_finish(surface);
        cairoCheck(cairo_surface_status(surface), "pdf");
    } else {
        cairo_surface_flush(surface);
        cairoCheck(cairo_surface_write_to_png_stream(surface, toStream, &out), "png");
    }
}

}  // namespace

DrawingFormat drawingFormatFor(const std::string& path) {
    if (hasExtension(path, ".svg")) return DrawingFormat::Svg;
    if (hasExtension(path, ".pdf")) return DrawingFormat::Pdf;
    if (hasExtension(path, ".png")) return DrawingFormat::Png;
    throw usageError("cannot tell the drawing format of '" + path + "': use .svg, .pdf or .png");
}

const char* drawingFormatName(DrawingFormat f) {
    switch (f) {
        case DrawingFormat::Svg:
            return "svg";
        case DrawingFormat::Pdf:
            return "pdf";
        case DrawingFormat::Png:
            return "png";
    }
    return "?";
}

std::vector<std::vector<openvdb::Vec2d>> outlineRings(const DrawnPath& p) {
    const std::size_t n = p.page.size();
    std::vector<openvdb::Vec2d> left(n), right(n);
    for (std::size_t i = 0; i < n; ++i) {
        // The offset direction bisects the neighbouring segments.
        const std::size_t a = i > 0 ? i - 1 : (p.closed ? n - 1 : 0);
        const std::size_t b = i + 1 < n ? i + 1 : (p.closed ? 0 : n - 1);
        openvdb::Vec2d t = p.page[b] - p.page[a];
        const double l = t.length();
        t = l > 0.0 ? t / l : openvdb::Vec2d(1.0, 0.0);
        const openvdb::Vec2d side(-t[1], t[0]);
        left[i] = p.page[i] + 0.5 * p.widths[i] * side;
        right[i] = p.page[i] - 0.5 * p.widths[i] * side;
    }
    std::reverse(right.begin(), right.end());
    if (p.closed) return {left, right};
    left.insert(left.end(), right.begin(), right.end());
    return {left};
}

void writeDrawing(std::ostream& out, const Drawing& d, DrawingFormat format) {
    if (format == DrawingFormat::Svg)
        writeSvg(out, d);
    else
        writeCairo(out, d, format);
    if (!out) throw outputError("cannot write the drawing");
}

void writeLinesObj(std::ostream& out, const Drawing& d) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "# eye %.17g %.17g %.17g\n", d.eye[0], d.eye[1], d.eye[2]);
    out << buf << "# vdb_hatch draw: the visible lines in world space, a group per kind\n";
    std::size_t next = 1;  // OBJ indices start at 1
    for (const LineKindInfo& kind : lineKinds()) {
        const std::vector<DrawnPath>& paths = d.paths(kind.kind);
        if (paths.empty()) continue;
        out << "g " << kind.name << "\n";
        for (const DrawnPath& p : paths) {
            for (const openvdb::Vec3d& w : p.world) {
                std::snprintf(buf, sizeof(buf), "v %.17g %.17g %.17g\n", w[0], w[1], w[2]);
                out << buf;
            }
            out << 'l';
            for (std::size_t i = 0; i < p.world.size(); ++i) out << ' ' << next + i;
            if (p.closed && p.world.size() > 2) out << ' ' << next;
            out << '\n';
            next += p.world.size();
        }
    }
    if (!out) throw outputError("cannot write the lines' OBJ");
}

}  // namespace vdbhatch
