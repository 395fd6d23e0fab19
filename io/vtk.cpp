#include "io/vtk.hpp"

#include "io/number_text.hpp"

namespace crumble {

namespace {

template <class T>
void data_array(std::string& out, const char* name, const char* type,
                std::initializer_list<const std::vector<T>*> components) {
    out += "<DataArray type=\"";
    out += type;
    out += "\" Name=\"";
    out += name;
    out +=
        "\" NumberOfComponents=\"" + std::to_string(components.size()) + "\" format=\"ascii\">\n";
    const std::size_t n = (*components.begin())->size();
    for (std::size_t i = 0; i < n; ++i) {
        for (const std::vector<T>* c : components) {
            put_number(out, (*c)[i]);
            out += ' ';
        }
        out += '\n';
    }
    out += "</DataArray>\n";
}

} // namespace

void write_vtp(std::ostream& out, const Frame& f, const FrameFields& fields) {
    const std::size_t n = f.size();
    std::string s;
    s.reserve(n * 200);
    s += "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
         "byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n<PolyData>\n<Piece NumberOfPoints=\"" +
         std::to_string(n) + "\" NumberOfVerts=\"" + std::to_string(n) + "\">\n";
    s += "<Points>\n";
    data_array(s, "position", "Float64", {&f.position.x, &f.position.y, &f.position.z});
    s += "</Points>\n<Verts>\n";
    std::vector<std::uint64_t> connectivity(n), offsets(n);
    for (std::size_t i = 0; i < n; ++i)
        connectivity[i] = i, offsets[i] = i + 1;
    data_array(s, "connectivity", "Int64", {&connectivity});
    data_array(s, "offsets", "Int64", {&offsets});
    s += "</Verts>\n<PointData Scalars=\"radius\">\n";
    data_array(s, "radius", "Float64", {&f.radius});
    data_array(s, "id", "UInt64", {&f.id});
    std::vector<std::uint64_t> parent(n), generation(n);
    for (std::size_t i = 0; i < n; ++i)
        parent[i] = f.parent_of(i), generation[i] = f.generation_of(i);
    data_array(s, "parent", "UInt64", {&parent});
    data_array(s, "generation", "UInt32", {&generation});
    if (fields.velocity)
        data_array(s, "velocity", "Float64", {&f.velocity.x, &f.velocity.y, &f.velocity.z});
    if (fields.spin)
        data_array(s, "spin", "Float64", {&f.spin.x, &f.spin.y, &f.spin.z});
    if (fields.stress)
        data_array(
            s, "stress", "Float64",
            {&f.stress.xx, &f.stress.yy, &f.stress.zz, &f.stress.xy, &f.stress.xz, &f.stress.yz});
    if (fields.q)
        data_array(s, "q", "Float64", {&f.q});
    if (fields.strength)
        data_array(s, "strength", "Float64", {&f.strength});
    s += "</PointData>\n</Piece>\n</PolyData>\n</VTKFile>\n";
    out << s;
}

void write_pvd(std::ostream& out, const std::vector<std::pair<double, std::string>>& datasets) {
    std::string s =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
    for (const auto& [time, file] : datasets) {
        s += "<DataSet timestep=\"";
        put_number(s, time);
        s += "\" part=\"0\" file=\"" + file + "\"/>\n";
    }
    s += "</Collection>\n</VTKFile>\n";
    out << s;
}

} // namespace crumble
