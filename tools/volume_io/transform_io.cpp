// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/transform_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <regex>
#include <sstream>
#include <vector>

#include <itkAffineTransform.h>
#include <itkCompositeTransform.h>
#include <itkTransformFactoryBase.h>
#include <itkTransformFileReader.h>
#include <itkTransformFileWriter.h>

#include "tools/common/errors.hpp"
#include "tools/volume_io/itk_readers.hpp"
#include "tools/common/files.hpp"

namespace fovea::io {
namespace {

using Transform3 = itk::Transform<double, 3, 3>;
using Composite3 = itk::CompositeTransform<double, 3>;

std::string describe(const itk::TransformBaseTemplate<double>* t) {
    std::string name = t->GetNameOfClass();
    if (const auto* c = dynamic_cast<const Composite3*>(t)) {
        name += "(";
        for (unsigned i = 0; i < c->GetNumberOfTransforms(); ++i)
            name += std::string(i ? ", " : "") + describe(c->GetNthTransformConstPointer(i));
        name += ")";
    }
    return name;
}

Vec3 transform_point(const Transform3& t, const Vec3& p) {
    const Transform3::OutputPointType q = t.TransformPoint(Transform3::InputPointType(p.data()));
    return {q[0], q[1], q[2]};
}

// The affine map of a linear transform, probed at the origin and the unit
// points, then checked at a far point (a transform that is not affine fails there).
AffineTransform probe(const Transform3& t, const std::string& path, const std::string& name) {
    AffineTransform a;
    a.offset = transform_point(t, {0.0, 0.0, 0.0});
    for (int j = 0; j < 3; ++j) {
        Vec3 e{0.0, 0.0, 0.0};
        e[j] = 1.0;
        const Vec3 c = transform_point(t, e) - a.offset;
        for (int i = 0; i < 3; ++i) a.matrix[i][j] = c[i];
    }
    const Vec3 far{123.0, -77.0, 251.0};
    const Vec3 expected = a.apply(far), got = transform_point(t, far);
    if (norm(expected - got) > 1e-6 * (1.0 + norm(got)))
        throw InputError(path, name + " is not an affine transform");
    for (const auto& row : a.matrix)
        for (double v : row)
            if (!std::isfinite(v)) throw InputError(path, name + " has non-finite parameters");
    return a;
}

// Checks made before ITK's text reader sees the file (it throws
// std::out_of_range on a type name without its _double_3_3 suffix, and
// reads HDF5 by another path we do not link): every "Transform:" line of a
// .tfm/.txt must name TYPE_double_N_M or TYPE_float_N_M.
std::string transform_text_problem(const std::string& path) {
    // Parameter counts of the supported types; ITK dereferences garbage when a count
    // does not match its type, or when parameters come before any "Transform:" (found by fuzzing).
    static const std::map<std::string, std::pair<std::vector<std::size_t>, std::vector<std::size_t>>> counts{
        {"AffineTransform", {{12}, {3}}},        {"Euler3DTransform", {{6}, {3, 4}}},
        {"VersorRigid3DTransform", {{6}, {3}}},  {"Similarity3DTransform", {{7}, {3}}},
        {"ScaleVersor3DTransform", {{9}, {3}}},  {"TranslationTransform", {{3}, {0}}},
        {"CompositeTransform", {{0}, {0}}},      {"MatrixOffsetTransformBase", {{12}, {3}}},
    };
    std::ifstream in(path, std::ios::binary);
    std::string line, type;
    auto numbers = [](const std::string& text, std::size_t& count) {
        std::istringstream words(text);
        count = 0;
        for (std::string w; words >> w; ++count) {
            char* end = nullptr;
            std::strtod(w.c_str(), &end);
            if (end != w.c_str() + w.size()) return false;
        }
        return true;
    };
    const auto trimmed = [](std::string text) {
        text.erase(0, text.find_first_not_of(" \t\r\n"));
        text.erase(text.find_last_not_of(" \t\r\n") + 1);
        return text;
    };
    for (int n = 0; n < 100000 && std::getline(in, line); ++n) {
        // Keys as ITK's text reader takes them: the text before the first ':', spaces trimmed, so
        // "Transform :Versor..." is a Transform line too (ITK made and leaked that one, found by fuzzing).
        const auto colon = line.find(':');
        if (line.empty() || line[0] == '#' || colon == std::string::npos) continue;
        const std::string key = trimmed(line.substr(0, colon)), value = line.substr(colon + 1);
        if (key == "Transform") {
            const std::string name = trimmed(value);
            const auto d = name.find("_double_"), f = name.find("_float_");
            const auto at = d != std::string::npos ? d + 8 : f != std::string::npos ? f + 7 : std::string::npos;
            const bool dims = at != std::string::npos && at + 3 == name.size() && std::isdigit((unsigned char)name[at]) &&
                              name[at + 1] == '_' && std::isdigit((unsigned char)name[at + 2]);
            if (!dims || d == 0 || f == 0) return "transform type '" + name + "' is not NAME_double_N_M";
            type = name.substr(0, std::min(d, f));
            if (name.substr(at) != "3_3") return type + " is not a 3-D transform (" + name.substr(at) + ")";
            if (!counts.count(type)) return "transform type " + type + " is not one fovea reads (linear 3-D transforms only)";
            continue;
        }
        const bool fixed = key == "FixedParameters", params = key == "Parameters";
        if (!fixed && !params) continue;
        if (type.empty()) return "parameters (line " + std::to_string(n + 1) + ") before any \"Transform:\" line";
        // ITK hands such a line to the composite itself, and CompositeTransform::SetParameters on a
        // composite with no components yet dereferences nothing (SEGV, found by fuzzing).
        if (type == "CompositeTransform")
            return "CompositeTransform has no parameters of its own (line " + std::to_string(n + 1) + ")";
        std::size_t count = 0;
        if (!numbers(value, count)) return "line " + std::to_string(n + 1) + ": parameters that are not numbers";
        const auto& allowed = fixed ? counts.at(type).second : counts.at(type).first;
        if (std::find(allowed.begin(), allowed.end(), count) == allowed.end())
            return type + " with " + std::to_string(count) + (fixed ? " fixed" : "") + " parameters (line " + std::to_string(n + 1) + ")";
    }
    return {};
}

}  // namespace

LoadedTransform read_affine_transform(const std::string& path) {
    files::check_input_file(path);
    // Only ITK's text IO is linked: its HDF5 IO would load about 30 more libraries (curl, TLS, Kerberos) into
    // every tool, and ITK's own message for other suffixes is a paragraph about IO factories.
    if (const std::string ext = files::extension_of(path); ext != ".tfm" && ext != ".txt")
        throw InputError(path, "unsupported transform file type '" + ext +
                                   "': fovea reads ITK text transforms (.tfm, .txt); convert others, e.g. ANTs' "
                                   "ConvertTransformFile 3 IN OUT.txt or SimpleITK's ReadTransform and WriteTransform");
    itk::TransformFactoryBase::RegisterDefaultTransforms();
    auto reader = itk::TransformFileReaderTemplate<double>::New();
    reader->SetFileName(path);
    if (const std::string problem = transform_text_problem(path); !problem.empty())
        throw InputError(path, "not a readable ITK transform file: " + problem);
    std::ostringstream chatter;
    struct RestoreCerr {
        std::streambuf* saved;
        ~RestoreCerr() { std::cerr.rdbuf(saved); }
    } restore{std::cerr.rdbuf(chatter.rdbuf())};
    try {
        reader->Update();
    } catch (const itk::ExceptionObject& e) {
        throw InputError(path, "not a readable ITK transform file: " + itk_reason(e));
    } catch (const std::exception& e) {
        // ITK's text reader lets std::out_of_range through on odd type names (found by fuzzing).
        throw InputError(path, std::string("not a readable ITK transform file: ") + e.what());
    }
    const auto* list = reader->GetTransformList();
    if (!list || list->empty()) throw InputError(path, "holds no transform");
    const auto* first = list->front().GetPointer();
    const std::string name = describe(first);
    if (list->size() > 1 && !dynamic_cast<const Composite3*>(first))
        throw InputError(path, "holds " + std::to_string(list->size()) + " transforms; expected one (or one CompositeTransform)");
    const auto* t3 = dynamic_cast<const Transform3*>(first);
    if (!t3)
        throw InputError(path, name + " is not a 3-D transform (input and output dimension " +
                                   std::to_string(first->GetInputSpaceDimension()) + ", " +
                                   std::to_string(first->GetOutputSpaceDimension()) + ")");
    if (!t3->IsLinear()) throw InputError(path, name + " is not linear (only affine transforms can be resampled here)");
    return {probe(*t3, path, name), name};
}

void write_affine_transform(const AffineTransform& t, const std::string& path) {
    auto affine = itk::AffineTransform<double, 3>::New();
    itk::AffineTransform<double, 3>::MatrixType m;
    itk::AffineTransform<double, 3>::OutputVectorType offset;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) m(i, j) = t.matrix[i][j];
        offset[i] = t.offset[i];
    }
    affine->SetMatrix(m);
    affine->SetOffset(offset);
    files::PendingOutput pending(path, ".tfm");
    auto writer = itk::TransformFileWriterTemplate<double>::New();
    writer->SetInput(affine);
    writer->SetFileName(pending.write_path().string());
    try {
        writer->Update();
    } catch (const itk::ExceptionObject& e) {
        throw InputError(path, "write failed: " + itk_reason(e));
    }
    pending.commit();
}

}  // namespace fovea::io
