/**
 * @class vtkRTESceneSource
 * @brief Ready-made participating-medium scenes generated in code (no download).
 *
 * Produces a vtkImageData with point arrays Extinction (sigma_t, 1/world unit), Albedo and
 * Anisotropy (Henyey-Greenstein g), and the scene's suggested light in field data
 * (SuggestedLightPosition, SuggestedLightPower). Scenes: 0 Cloud, 1 SmokePlume,
 * 2 TissuePhantom (world units: mm), 3 HomogeneousCube (uses the Homogeneous* settings).
 */
#ifndef vtkRTESceneSource_h
#define vtkRTESceneSource_h

#include "RadiativeTransferFiltersModule.h"
#include "vtkImageAlgorithm.h"

#include <string>

class RADIATIVETRANSFERFILTERS_EXPORT vtkRTESceneSource : public vtkImageAlgorithm
{
public:
  static vtkRTESceneSource* New();
  vtkTypeMacro(vtkRTESceneSource, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkSetMacro(Scene, int);
  vtkGetMacro(Scene, int);
  vtkSetVector3Macro(Dimensions, int);
  vtkGetVector3Macro(Dimensions, int);
  vtkSetMacro(Spacing, double);
  vtkGetMacro(Spacing, double);
  vtkSetMacro(HomogeneousExtinction, double);
  vtkGetMacro(HomogeneousExtinction, double);
  vtkSetMacro(HomogeneousAlbedo, double);
  vtkGetMacro(HomogeneousAlbedo, double);
  vtkSetMacro(HomogeneousAnisotropy, double);
  vtkGetMacro(HomogeneousAnisotropy, double);

protected:
  vtkRTESceneSource();
  ~vtkRTESceneSource() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  // an empty string, or the first bad property and why
  std::string CheckProperties() const;

  int Scene = 0;
  int Dimensions[3] = { 128, 128, 64 };
  double Spacing = 1.0;
  double HomogeneousExtinction = 0.2;
  double HomogeneousAlbedo = 0.9;
  double HomogeneousAnisotropy = 0.0;

private:
  vtkRTESceneSource(const vtkRTESceneSource&) = delete;
  void operator=(const vtkRTESceneSource&) = delete;
};

#endif
