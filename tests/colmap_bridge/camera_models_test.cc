#include "colmap_bridge/camera_models.h"

#include <gtest/gtest.h>

namespace wtmvs::bridge {
namespace {

TEST(CameraModels, IdsAreDenseAndNamesUnique) {
  const auto& models = CameraModels();
  ASSERT_EQ(models.size(), 18u);
  for (size_t i = 0; i < models.size(); ++i) {
    EXPECT_EQ(models[i].id, static_cast<int>(i));
    EXPECT_EQ(FindCameraModel(models[i].name), &models[i]);
    EXPECT_EQ(FindCameraModel(models[i].id), &models[i]);
  }
  EXPECT_EQ(FindCameraModel(18), nullptr);
  EXPECT_EQ(FindCameraModel("PINHOLE_X"), nullptr);
}

TEST(CameraModels, ParameterCountsMatchTheirDescription) {
  for (const auto& model : CameraModels()) {
    int commas = 0;
    for (const char* c = model.params_info; *c; ++c) commas += *c == ',';
    EXPECT_EQ(commas + 1, model.num_params) << model.name;
  }
  EXPECT_EQ(FindCameraModel("FULL_OPENCV")->num_params, 12);
  EXPECT_EQ(FindCameraModel("RAD_TAN_THIN_PRISM_FISHEYE")->num_params, 16);
}

TEST(CameraModels, ExtraParamsAreTheDistortion) {
  EXPECT_TRUE(ExtraParamIndices(*FindCameraModel("PINHOLE")).empty());
  EXPECT_TRUE(ExtraParamIndices(*FindCameraModel("SIMPLE_PINHOLE")).empty());
  EXPECT_EQ(ExtraParamIndices(*FindCameraModel("SIMPLE_RADIAL")), std::vector<int>({3}));
  EXPECT_EQ(ExtraParamIndices(*FindCameraModel("OPENCV")), std::vector<int>({4, 5, 6, 7}));
  EXPECT_EQ(ExtraParamIndices(*FindCameraModel("EQUIRECTANGULAR")).size(), 2u);
}

}  // namespace
}  // namespace wtmvs::bridge
