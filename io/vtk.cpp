#include "io/vtk.hpp"

#include "engine/core/errors.hpp"
#include "io/number_text.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <variant>

namespace crumble {

namespace {

using Values =
    std::variant<std::vector<double>, std::vector<std::int64_t>, std::vector<std::int32_t>>;

// Int32 when every value fits (connectivity, offsets, generations: 4 bytes a
// value saved), else Int64.
Values narrowest(const std::vector<std::int64_t>& v) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    if (!v.empty() && (*lo < std::numeric_limits<std::int32_t>::min() ||
                       *hi > std::numeric_limits<std::int32_t>::max()))
        return v;
    return std::vector<std::int32_t>(v.begin(), v.end());
}

struct DataArray {
    std::string name;
    int components = 1;
    // ParaView's order for a symmetric tensor's six components, and the
    // names it shows them by.
    std::vector<std::string> component_names;
    Values values; // tuples one after the other
};

// One PolyData piece: points, vertex / line / polygon cells, point and cell
// arrays.
struct Piece {
    std::vector<double> points; // x, y, z per point
    struct Cells {
        std::vector<std::int64_t> connectivity, offsets;
        void add(std::initializer_list<std::int64_t> points) {
            connectivity.insert(connectivity.end(), points);
            offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
        }
    } verts, lines, polys;
    std::vector<DataArray> point_data, cell_data;
    std::string point_scalars, point_tensors, cell_scalars;
    std::size_t point_count() const { return points.size() / 3; }
};

const char* type_name(const Values& v) {
    return std::holds_alternative<std::vector<double>>(v)         ? "Float64"
           : std::holds_alternative<std::vector<std::int64_t>>(v) ? "Int64"
                                                                  : "Int32";
}

template <class T> void append_little_endian(std::string& out, const std::vector<T>& v) {
    if constexpr (std::endian::native == std::endian::little) {
        out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    } else {
        for (const T& x : v) {
            char b[sizeof(T)];
            std::memcpy(b, &x, sizeof(T));
            std::reverse(b, b + sizeof(T));
            out.append(b, sizeof(T));
        }
    }
}

class PieceWriter {
public:
    explicit PieceWriter(VtkEncoding e) : encoding_(e) {}

    std::string write(const Piece& p) {
        const auto count = [](const Piece::Cells& c) { return std::to_string(c.offsets.size()); };
        xml_ = "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
               "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n"
               "<Piece NumberOfPoints=\"" +
               std::to_string(p.point_count()) + "\" NumberOfVerts=\"" + count(p.verts) +
               "\" NumberOfLines=\"" + count(p.lines) + "\" NumberOfStrips=\"0\" NumberOfPolys=\"" +
               count(p.polys) + "\">\n";
        xml_ += "<Points>\n";
        array({"Points", 3, {}, p.points});
        xml_ += "</Points>\n";
        cells("Verts", p.verts);
        cells("Lines", p.lines);
        cells("Polys", p.polys);
        attributes("PointData", p.point_data, p.point_scalars, p.point_tensors);
        attributes("CellData", p.cell_data, p.cell_scalars, "");
        xml_ += "</Piece>\n</PolyData>\n";
        if (encoding_ == VtkEncoding::binary) {
            // The data start after the '_'; each array is its byte count
            // (UInt64), then its values.
            xml_ += "<AppendedData encoding=\"raw\">\n_";
            xml_ += appended_;
            xml_ += "\n</AppendedData>\n";
        }
        xml_ += "</VTKFile>\n";
        return std::move(xml_);
    }

private:
    void cells(const char* section, const Piece::Cells& c) {
        if (c.offsets.empty())
            return;
        xml_ += std::string("<") + section + ">\n";
        array({"connectivity", 1, {}, narrowest(c.connectivity)});
        array({"offsets", 1, {}, narrowest(c.offsets)});
        xml_ += std::string("</") + section + ">\n";
    }

    void attributes(const char* section, const std::vector<DataArray>& arrays,
                    const std::string& scalars, const std::string& tensors) {
        xml_ += std::string("<") + section;
        if (!scalars.empty())
            xml_ += " Scalars=\"" + scalars + "\"";
        if (!tensors.empty())
            xml_ += " Tensors=\"" + tensors + "\"";
        xml_ += ">\n";
        for (const DataArray& a : arrays)
            array(a);
        xml_ += std::string("</") + section + ">\n";
    }

    void array(const DataArray& a) {
        xml_ += "<DataArray type=\"";
        xml_ += type_name(a.values);
        xml_ += "\" Name=\"" + a.name + "\" NumberOfComponents=\"" + std::to_string(a.components) +
                "\"";
        for (std::size_t c = 0; c < a.component_names.size(); ++c)
            xml_ += " ComponentName" + std::to_string(c) + "=\"" + a.component_names[c] + "\"";
        if (encoding_ == VtkEncoding::binary) {
            xml_ += " format=\"appended\" offset=\"" + std::to_string(appended_.size()) + "\"/>\n";
            std::visit(
                [&](const auto& v) {
                    const std::uint64_t bytes = v.size() * sizeof(v[0]);
                    append_little_endian(appended_, std::vector<std::uint64_t>{bytes});
                    append_little_endian(appended_, v);
                },
                a.values);
            return;
        }
        xml_ += " format=\"ascii\">\n";
        std::visit(
            [&](const auto& v) {
                for (std::size_t i = 0; i < v.size(); ++i) {
                    if constexpr (std::is_same_v<std::decay_t<decltype(v[0])>, double>)
                        put_number(xml_, v[i]);
                    else if (v[i] < 0)
                        xml_ += '-', put_number(xml_, static_cast<std::uint64_t>(
                                                          -static_cast<std::int64_t>(v[i])));
                    else
                        put_number(xml_, static_cast<std::uint64_t>(v[i]));
                    xml_ += (i + 1) % a.components == 0 ? '\n' : ' ';
                }
            },
            a.values);
        xml_ += "</DataArray>\n";
    }

    VtkEncoding encoding_;
    std::string xml_, appended_;
};

void emit(std::ostream& out, const Piece& p, VtkEncoding e) {
    out << PieceWriter(e).write(p);
}

std::vector<double> interleaved(std::initializer_list<const std::vector<double>*> columns) {
    const std::size_t n = (*columns.begin())->size(), k = columns.size();
    std::vector<double> out(n * k);
    std::size_t c = 0;
    for (const std::vector<double>* col : columns) {
        for (std::size_t i = 0; i < n; ++i)
            out[i * k + c] = (*col)[i];
        ++c;
    }
    return out;
}

std::vector<double> centres(const Frame& f) {
    return interleaved({&f.position.x, &f.position.y, &f.position.z});
}

template <class T> std::vector<std::int64_t> signed_ids(const std::vector<T>& v) {
    return {v.begin(), v.end()};
}

void add_point(Piece& p, Vec3 v) {
    p.points.insert(p.points.end(), {v.x, v.y, v.z});
}

} // namespace

void write_particles_vtp(std::ostream& out, const Frame& f, const FrameFields& fields,
                         VtkEncoding encoding) {
    const std::size_t n = f.size();
    Piece p;
    p.points = centres(f);
    p.verts.connectivity.resize(n);
    p.verts.offsets.resize(n);
    for (std::size_t i = 0; i < n; ++i)
        p.verts.connectivity[i] = static_cast<std::int64_t>(i),
        p.verts.offsets[i] = static_cast<std::int64_t>(i + 1);
    std::vector<std::int64_t> parent(n), generation(n);
    for (std::size_t i = 0; i < n; ++i) {
        // The trajectory's 2^64-1 for "no parent" reads as 1.8e19 in a
        // spreadsheet or a threshold filter; -1 cannot be mistaken for an id.
        parent[i] = f.parent_of(i) == no_parent ? -1 : static_cast<std::int64_t>(f.parent_of(i));
        generation[i] = f.generation_of(i);
    }
    p.point_scalars = "radius";
    p.point_data.push_back({"radius", 1, {}, f.radius});
    p.point_data.push_back({"id", 1, {}, signed_ids(f.id)});
    p.point_data.push_back({"parent", 1, {}, std::move(parent)});
    p.point_data.push_back({"generation", 1, {}, narrowest(generation)});
    if (fields.velocity)
        p.point_data.push_back(
            {"velocity", 3, {}, interleaved({&f.velocity.x, &f.velocity.y, &f.velocity.z})});
    if (fields.spin)
        p.point_data.push_back({"spin", 3, {}, interleaved({&f.spin.x, &f.spin.y, &f.spin.z})});
    if (fields.stress) {
        p.point_tensors = "stress";
        p.point_data.push_back({"stress",
                                6,
                                {"XX", "YY", "ZZ", "XY", "YZ", "XZ"},
                                interleaved({&f.stress.xx, &f.stress.yy, &f.stress.zz, &f.stress.xy,
                                             &f.stress.yz, &f.stress.xz})});
    }
    if (fields.q)
        p.point_data.push_back({"q", 1, {}, f.q});
    if (fields.strength)
        p.point_data.push_back({"strength", 1, {}, f.strength});
    emit(out, p, encoding);
}

void write_contacts_vtp(std::ostream& out, const Frame& f, VtkEncoding encoding) {
    const ContactFrame& c = f.contacts;
    Piece p;
    p.points = centres(f);
    p.point_data.push_back({"radius", 1, {}, f.radius});
    p.point_data.push_back({"id", 1, {}, signed_ids(f.id)});
    const auto index = [&](std::uint64_t id) {
        const auto i = f.find(id);
        if (!i)
            throw InputError("the frame at step " + std::to_string(f.step) +
                             " has a contact with particle " + std::to_string(id) +
                             ", which it does not hold");
        return static_cast<std::int64_t>(*i);
    };
    for (std::size_t k = 0; k < c.size(); ++k)
        p.lines.add({index(c.a[k]), index(c.b[k])});
    p.cell_scalars = "normal_force";
    p.cell_data.push_back({"normal_force", 1, {}, c.normal_force});
    p.cell_data.push_back(
        {"tangential_force",
         3,
         {},
         interleaved({&c.tangential_force.x, &c.tangential_force.y, &c.tangential_force.z})});
    p.cell_data.push_back({"a", 1, {}, signed_ids(c.a)});
    p.cell_data.push_back({"b", 1, {}, signed_ids(c.b)});
    emit(out, p, encoding);
}

void write_walls_vtp(std::ostream& out, const Frame& f, VtkEncoding encoding) {
    // Planes are infinite: draw each over the particles' bounding box, seen
    // along its normal, with a margin of a tenth of the box's size.
    Vec3 lo{0, 0, 0}, hi{0, 0, 0};
    if (f.size() > 0) {
        const double inf = std::numeric_limits<double>::infinity();
        lo = {inf, inf, inf}, hi = {-inf, -inf, -inf};
        for (std::size_t i = 0; i < f.size(); ++i) {
            const double r = f.radius[i];
            lo = {std::min(lo.x, f.position.x[i] - r), std::min(lo.y, f.position.y[i] - r),
                  std::min(lo.z, f.position.z[i] - r)};
            hi = {std::max(hi.x, f.position.x[i] + r), std::max(hi.y, f.position.y[i] + r),
                  std::max(hi.z, f.position.z[i] + r)};
        }
    }
    const double margin = std::max(0.1 * norm(hi - lo), 1e-3);
    Piece p;
    std::vector<std::int64_t> wall_of_cell;
    std::vector<double> force;
    for (std::size_t w = 0; w < f.boundary.walls.size(); ++w) {
        const WallShape& s = f.boundary.walls[w];
        const Vec3 u = any_perpendicular(s.normal), v = cross(s.normal, u);
        const std::int64_t first = static_cast<std::int64_t>(p.point_count());
        std::size_t cells = 0;
        if (s.kind == WallKind::plane) {
            double u0 = std::numeric_limits<double>::infinity(), u1 = -u0, v0 = u0, v1 = -u0;
            for (int corner = 0; corner < 8; ++corner) {
                const Vec3 c{corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                             corner & 4 ? hi.z : lo.z};
                const double cu = dot(c - s.point, u), cv = dot(c - s.point, v);
                u0 = std::min(u0, cu), u1 = std::max(u1, cu);
                v0 = std::min(v0, cv), v1 = std::max(v1, cv);
            }
            u0 -= margin, u1 += margin, v0 -= margin, v1 += margin;
            for (const auto& [a, b] : {std::pair{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}})
                add_point(p, s.point + a * u + b * v);
            p.polys.add({first, first + 1, first + 2, first + 3});
            cells = 1;
        } else {
            // Facets within 0.1 % of the radius of the true mantle.
            const int around = 72;
            for (int k = 0; k < around; ++k) {
                const double phi = 2.0 * std::numbers::pi * k / around;
                const Vec3 radial = s.radius * (std::cos(phi) * u + std::sin(phi) * v);
                add_point(p, s.point + radial);
                add_point(p, s.point + s.height * s.normal + radial);
            }
            for (int k = 0; k < around; ++k) {
                const std::int64_t a = first + 2 * k, b = first + 2 * ((k + 1) % around);
                p.polys.add({a, b, b + 1, a + 1});
            }
            cells = around;
        }
        for (std::size_t c = 0; c < cells; ++c) {
            wall_of_cell.push_back(static_cast<std::int64_t>(w));
            force.insert(force.end(), {s.force.x, s.force.y, s.force.z});
        }
    }
    p.cell_scalars = "wall";
    p.cell_data.push_back({"wall", 1, {}, std::move(wall_of_cell)});
    p.cell_data.push_back({"force", 3, {}, std::move(force)});
    emit(out, p, encoding);
}

void write_membrane_vtp(std::ostream& out, const Frame& f, VtkEncoding encoding) {
    const BoundaryFrame& b = f.boundary;
    Piece p;
    p.points = interleaved({&b.membrane_nodes.x, &b.membrane_nodes.y, &b.membrane_nodes.z});
    for (std::size_t t = 0; t + 2 < b.membrane_triangles.size(); t += 3)
        p.polys.add(
            {b.membrane_triangles[t], b.membrane_triangles[t + 1], b.membrane_triangles[t + 2]});
    emit(out, p, encoding);
}

void write_pvd(std::ostream& out, const std::vector<PvdDataSet>& datasets) {
    std::string s =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
    for (const PvdDataSet& d : datasets) {
        s += "<DataSet timestep=\"";
        put_number(s, d.time);
        s += "\" part=\"" + std::to_string(d.part) + "\" name=\"" + d.name + "\" file=\"" + d.file +
             "\"/>\n";
    }
    s += "</Collection>\n</VTKFile>\n";
    out << s;
}

} // namespace crumble
