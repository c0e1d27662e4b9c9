<ServerManagerConfiguration>
  <!-- ===================================================================== sources -->
  <ProxyGroup name="sources">
    <SourceProxy name="RTESceneSource" class="vtkRTESceneSource" label="RTE Scene">
      <Documentation short_help="Ready-made participating-medium scenes."
                     long_help="Generates a heterogeneous participating medium on a regular grid, in code (no download).">
        Point arrays Extinction (sigma_t in 1/world unit), Albedo (0..1) and Anisotropy
        (Henyey-Greenstein g), ready for RTE Initial Approximation. The scene's suggested light
        is in the field data (SuggestedLightPosition, SuggestedLightPower).
      </Documentation>
      <IntVectorProperty name="Scene" command="SetScene" number_of_elements="1" default_values="0">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Cloud" />
          <Entry value="1" text="Smoke plume" />
          <Entry value="2" text="Tissue phantom (mm)" />
          <Entry value="3" text="Homogeneous cube" />
        </EnumerationDomain>
        <Documentation>
          Cloud: cumulus-like puffs eroded by fractal noise (albedo 0.97, g 0.6). Smoke plume: a
          rising, spreading column (albedo 0.8, g 0.3). Tissue phantom: three layers with an
          absorbing inclusion, coefficients in 1/mm (use a spacing of 0.1-0.25 mm). Homogeneous
          cube: one medium set by the Homogeneous properties, light at the centre.
        </Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Dimensions" command="SetDimensions" number_of_elements="3" default_values="128 128 64">
        <IntRangeDomain name="range" min="1 1 1" max="4096 4096 4096" />
        <Documentation>Number of grid points along x, y and z (128 x 128 x 64 is the paper's grid).</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="Spacing" command="SetSpacing" number_of_elements="1" default_values="1.0">
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Grid spacing in world units (the same on every axis).</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="HomogeneousExtinction" command="SetHomogeneousExtinction" number_of_elements="1" default_values="0.2" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Homogeneous cube only: sigma_t in 1/world unit.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="Scene" value="3" /></Hints>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="HomogeneousAlbedo" command="SetHomogeneousAlbedo" number_of_elements="1" default_values="0.9" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" max="1" />
        <Documentation>Homogeneous cube only: single-scattering albedo.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="Scene" value="3" /></Hints>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="HomogeneousAnisotropy" command="SetHomogeneousAnisotropy" number_of_elements="1" default_values="0.0" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="-0.99" max="0.99" />
        <Documentation>Homogeneous cube only: Henyey-Greenstein g.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="Scene" value="3" /></Hints>
      </DoubleVectorProperty>
      <Hints>
        <ShowInMenu category="Radiative Transfer" />
      </Hints>
    </SourceProxy>
  </ProxyGroup>

  <!-- ===================================================================== filters -->
  <ProxyGroup name="filters">
    <!-- ............................................................ InitialApproximation -->
    <SourceProxy name="RTEInitialApproximation" class="vtkRTEInitialApproximation" label="RTE Initial Approximation">
      <Documentation short_help="Direct term, diffusion guess of the media term, and the volumetric source."
                     long_help="First stage of the radiative transfer solver: ray marches the direct light from each point light and estimates the scattered light from diffusion theory.">
        The direct term is ray marched from each light through the inhomogeneous medium
        (Phi(r+d) = Phi(r) exp(-sigma_t d), L_d = Phi/r^2). The media term (light scattered at
        least once) is guessed from diffusion theory (paper eqs. 8-9) with the attenuation taken
        along the ray through the actual medium, and the volumetric source Q (the direct light
        scattered once) is computed for each of the 12 FCC directions. Outputs, on the
        association of the extinction array: MediumExtinction, MediumAlbedo, MediumAnisotropy,
        DirectFluence, OpticalDepth (one component per light), Source and MediaRadiance (12
        components), MediaFluence and TotalFluence, all in physical units (power per world
        unit squared). Connect RTE FCC Iteration next.
      </Documentation>
      <InputProperty name="Input" command="SetInputConnection">
        <ProxyGroupDomain name="groups">
          <Group name="sources" />
          <Group name="filters" />
        </ProxyGroupDomain>
        <DataTypeDomain name="input_type">
          <DataType value="vtkImageData" />
        </DataTypeDomain>
        <InputArrayDomain name="input_array" attribute_type="any" number_of_components="1" />
        <Documentation>A vtkImageData with the medium's extinction (and optionally albedo and anisotropy) as point or cell arrays.</Documentation>
      </InputProperty>
      <StringVectorProperty name="ExtinctionArray" command="SetInputArrayToProcess"
                            number_of_elements="5" element_types="0 0 0 0 2" default_values="0">
        <RTEArrayListDomain name="a_by_name" attribute_type="Scalars" input_domain_name="input_array" default_array="Extinction">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEArrayListDomain>
        <ArrayListDomain name="array_list" attribute_type="Scalars" input_domain_name="input_array">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </ArrayListDomain>
        <Documentation>
          The extinction coefficient sigma_t in 1/world unit (times DensityScale). Point arrays
          put the solver lattice on the image points, cell arrays on the cell centres; the
          outputs go to the same association.
        </Documentation>
      </StringVectorProperty>
      <DoubleVectorProperty name="DensityScale" command="SetDensityScale" number_of_elements="1" default_values="1.0">
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Multiplies the extinction array (for example to turn a density field into sigma_t).</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="UseAlbedoArray" command="SetUseAlbedoArray" number_of_elements="1" default_values="0">
        <RTEArrayPresentDomain name="a_present" array="Albedo">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEArrayPresentDomain>
        <BooleanDomain name="bool" />
        <Documentation>Take the albedo from AlbedoArray instead of the constant Albedo. On by default when the input has an array named Albedo (which AlbedoArray then selects).</Documentation>
      </IntVectorProperty>
      <StringVectorProperty name="AlbedoArray" command="SetInputArrayToProcess"
                            number_of_elements="5" element_types="0 0 0 0 2" default_values="1">
        <RTEArrayListDomain name="a_by_name" attribute_type="Scalars" input_domain_name="input_array" default_array="Albedo">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEArrayListDomain>
        <ArrayListDomain name="array_list" attribute_type="Scalars" input_domain_name="input_array">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </ArrayListDomain>
        <Documentation>Single-scattering albedo a = sigma_s / sigma_t in [0, 1], with the association of the extinction array.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="UseAlbedoArray" value="1" /></Hints>
      </StringVectorProperty>
      <DoubleVectorProperty name="Albedo" command="SetAlbedo" number_of_elements="1" default_values="0.9">
        <DoubleRangeDomain name="range" min="0" max="1" />
        <Documentation>Constant single-scattering albedo in [0, 1] (when UseAlbedoArray is off).</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="UseAlbedoArray" value="0" /></Hints>
      </DoubleVectorProperty>
      <IntVectorProperty name="UseAnisotropyArray" command="SetUseAnisotropyArray" number_of_elements="1" default_values="0">
        <RTEArrayPresentDomain name="a_present" array="Anisotropy">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEArrayPresentDomain>
        <BooleanDomain name="bool" />
        <Documentation>Take the Henyey-Greenstein anisotropy from AnisotropyArray instead of the constant Anisotropy. On by default when the input has an array named Anisotropy (which AnisotropyArray then selects).</Documentation>
      </IntVectorProperty>
      <StringVectorProperty name="AnisotropyArray" command="SetInputArrayToProcess"
                            number_of_elements="5" element_types="0 0 0 0 2" default_values="2">
        <RTEArrayListDomain name="a_by_name" attribute_type="Scalars" input_domain_name="input_array" default_array="Anisotropy">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEArrayListDomain>
        <ArrayListDomain name="array_list" attribute_type="Scalars" input_domain_name="input_array">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </ArrayListDomain>
        <Documentation>Henyey-Greenstein mean cosine g with |g| &lt; 1, with the association of the extinction array.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="UseAnisotropyArray" value="1" /></Hints>
      </StringVectorProperty>
      <DoubleVectorProperty name="Anisotropy" command="SetAnisotropy" number_of_elements="1" default_values="0.0">
        <DoubleRangeDomain name="range" min="-0.99" max="0.99" />
        <Documentation>
          Constant Henyey-Greenstein g (when UseAnisotropyArray is off). The phase function is
          discretised on the 12 FCC directions keeping both its normalisation and its mean
          cosine (docs/Physics.md).
        </Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="UseAnisotropyArray" value="0" /></Hints>
      </DoubleVectorProperty>
      <IntVectorProperty name="MainLight" command="SetMainLight" number_of_elements="1" default_values="1">
        <BooleanDomain name="bool" />
        <Documentation>Use the main light (LightPosition, LightPower). Off: only the AdditionalLights (at least one light is needed).</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="LightPosition" command="SetLightPosition" number_of_elements="3" default_values="0 0 0">
        <RTEFieldValueDomain name="input_suggestion" array="SuggestedLightPosition">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEFieldValueDomain>
        <BoundsDomain name="range" default_mode="mid">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </BoundsDomain>
        <Documentation>Position of the main isotropic point light in world coordinates (inside or outside the volume). Defaults to the input's SuggestedLightPosition field value (RTE Scene sets one) when the input carries it, else to the centre of the input (defaults from the input need its data: always in the GUI; in pvbatch once the input has been updated, else 0 0 0).</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="LightPower" command="SetLightPower" number_of_elements="1" default_values="1.0">
        <RTEFieldValueDomain name="input_suggestion" array="SuggestedLightPower">
          <RequiredProperties>
            <Property name="Input" function="Input" />
          </RequiredProperties>
        </RTEFieldValueDomain>
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Power P of the main light (its radiant intensity is P / 4 pi). Fluences are in the same power unit per world unit squared. Defaults to the input's SuggestedLightPower field value when it carries one, else 1.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="AdditionalLights" command="AddAdditionalLight" clean_command="RemoveAllAdditionalLights"
                            repeat_command="1" number_of_elements_per_command="4" number_of_elements="0" use_index="0"
                            si_class="vtkSIRTECountedDoubleVectorProperty" count_command="SetAdditionalLightsValueCount">
        <Documentation>Further isotropic point lights, each given as x, y, z, power (world units; 4 values per light: any other count is an error). Their contributions are superposed.</Documentation>
        <Hints>
          <ShowComponentLabels>
            <ComponentLabel component="0" label="x" />
            <ComponentLabel component="1" label="y" />
            <ComponentLabel component="2" label="z" />
            <ComponentLabel component="3" label="power" />
          </ShowComponentLabels>
        </Hints>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="RayMarchStep" command="SetRayMarchStep" number_of_elements="1" default_values="0.5" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0.01" max="4" />
        <Documentation>Step of the direct-term ray marching, in units of the smallest grid spacing (at least 0.001). Smaller is more accurate in strongly varying media and slower.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="OpticalDepthMethod" command="SetOpticalDepthMethod" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="Exact" />
          <Entry value="2" text="Propagated" />
        </EnumerationDomain>
        <Documentation>How the optical depth from each light to each point is found. Exact: a ray march from the light to every point (its cost grows as N^(4/3) for N points). Propagated: outward from the light, each point marches only 5 cell diagonals back towards it and interpolates the points there, nearer the light (short characteristics; cost grows as N; every backend). Against Exact on the Cloud its error is 0.8 % in the direct fluence and 2.3 % in the source at 64 x 64 x 32, 0.4 % and 0.8 % at 256 x 256 x 128 (relative L2; up to 0.8 in the optical depth on shadow edges), none in a homogeneous medium; at 256 x 256 x 128 the stage ran 3.4x faster on a 2-core VM (docs/Accuracy.md, BENCHMARKS.md). Auto: Propagated when the ray-march step is at least one grid step (the Draft preset's), otherwise Exact. The field data OpticalDepthMethod says which ran.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="TransportCorrection" command="SetTransportCorrection" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="Off" />
          <Entry value="2" text="On" />
        </EnumerationDomain>
        <Documentation>The transport (similarity) correction of forward-scattering media: the forward part g of each scattering event stays on the direct beam, and the media term is solved for sigma_t (1 - a g), albedo a (1 - g) / (1 - a g), g 0, which the 12 lattice directions can carry (a forward peak they cannot). Against Monte Carlo (docs/Accuracy.md, with near-light scattering) it took tissue at g 0.9 from 91 % to 10 % (iterated) and from 3.6 % to 1.8 % (the diffusion solve alone), and the absorbed power from -23 % to -0.02 %. Auto: on where the largest g reaches 0.7 and the media term is computed (at g 0.6 the fluence was better with it too, but the image against Mitsuba 3 better on one scene and worse on the cloud: On corrects it); off for single scattering, which draws the real phase function. With it, MediumExtinction / MediumAlbedo / MediumAnisotropy stay the medium as given (the render scatters with the real g), TransportExtinction / TransportAlbedo hold the corrected medium FCC Iteration solves, and DirectFluence and OpticalDepth include the forward-scattered light; the field data TransportCorrection says whether it was applied.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="NearLightCells" command="SetNearLightCells" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <IntRangeDomain name="range" min="-1" max="4" />
        <Documentation>Near-light scattering: the first collisions in the cells next to each light are scattered by virtual point lights at the cells' centres, whose light is ray marched like the direct term, instead of by the 12 lattice directions, which carry a concentrated source along 12 rays (ray effects: along a lattice direction the converged iteration was 2.5x to 46x Monte Carlo's fluence at 3 to 15 voxels from the light, albedo 0.5). 0 (default): the light's own cell (1 virtual light on a lattice point, 8 at a cell corner); 1 also its neighbours (27 or 64; each costs about one light's ray march); -1 off. Against MCX (docs/Accuracy.md) 0 took the iterated fluence's L2 error from 30 % to 17 % at albedo 0.5, 21 % to 11 % in a thin medium, 23 % to 10 % for tissue at g 0.9; 1 to 9 %, 6 % and 8 %. Applied when the media term is computed and a light lies in the medium; the once-scattered fluence is the array NearLightFluence, included in MediaFluence and TotalFluence and rendered as isotropic radiance; the field data NearLightVirtualLights and NearLightScatteredFraction say how much it carried.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Accuracy" command="SetAccuracy" number_of_elements="1" default_values="0">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Custom" />
          <Entry value="1" text="Draft" />
          <Entry value="2" text="Balanced" />
          <Entry value="3" text="Reference" />
        </EnumerationDomain>
        <Documentation>Accuracy preset: grid refinement, ray-march step, and (for a downstream FCC Iteration with UseAccuracyPreset on) tolerance and iteration limit, set together. Draft: grid x0.5 per axis, step 1, tolerance 1e-3; Balanced: the input grid, step 0.5, tolerance 1e-4; Reference: grid x2 per axis, step 0.25, tolerance 1e-6. Custom uses GridRefinement, RayMarchStep and the iteration's own properties. What each costs and achieves on the reference scenes: docs/Accuracy.md. Refinement other than 1 needs a single-rank run and point data.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="GridRefinement" command="SetGridRefinement" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0.125" max="16" />
        <Documentation>Accuracy Custom: resample the medium by this factor per axis before solving, keeping the box its voxels cover (each point stands for the cell of one spacing around it: n points of spacing h become round(n x factor) points of spacing n h / round(n x factor)) (trilinear in extinction, albedo and anisotropy); 1 solves on the input grid. The outputs are on the refined grid. Single-rank runs, point data.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="Effects" command="SetEffects" number_of_elements="1" default_values="0">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="Direct only" />
          <Entry value="2" text="Single scattering" />
          <Entry value="3" text="Multiple scattering" />
        </EnumerationDomain>
        <Documentation>Which effects to simulate. Auto analyses the scene first (per light: the distance and optical depth to the medium; the albedo and anisotropy ranges; the occupied part of the grid; the optical extent of the medium) and does only the work it calls for: nothing when there is no medium or no light; the direct term only when the albedo is 0 everywhere (exact); single scattering, without iteration, when the multiply-scattered share of the scattered light is estimated below 5% (estimate: max albedo x (1 - exp(-optical extent)), measured to bound the error of the rendered radiance, docs/Effects.md); otherwise the full multiple-scattering solve, with the iteration cropped to the medium's bounding box when that box holds at most 80% of the grid (exact inside it; the media term in the vacuum outside is then 0), and lights whose fluence in the medium is bounded below 1e-4 of the strongest light's dropped. The choice and its reasons are printed and stored in the field data (Effects, EffectsReport). Distributed runs take multiple scattering under Auto. Under Direct only and Single scattering, MediaFluence is not computed (0).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="DiffusionGuess" command="SetDiffusionGuess" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <BooleanDomain name="bool" />
        <Documentation>Start the media term from the diffusion-theory guess (on) or from zero (off). The guess saves iterations; the converged answer is the same.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="MediaGuess" command="SetMediaGuess" number_of_elements="1" default_values="1">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Analytic" />
          <Entry value="1" text="Diffusion solve" />
        </EnumerationDomain>
        <Documentation>How the media term is guessed. Diffusion solve (default): a numerical diffusion solve on the grid (finite volumes, harmonic-mean diffusion coefficient 1/(3 sigma_t (1 - albedo g)), Marshak vacuum boundary, conjugate gradients) fed with the exact collided source; its fluence is output as DiffusionFluence. Against MCX on the reference scenes it is the more accurate answer in optically thick, highly scattering and forward-scattering media (tissue at g 0.9: 4.3 % L2 where the converged iteration is at 92 %; at albedo 0.5 its per-voxel error is 39 %, and in thin media it is wrong: fog of 3 mean free paths across, absorbed power +52 %, docs/Accuracy.md): in thick media run FCCIteration with NumberOfIterations 0 to keep it as the media term; in thin media iterate. Analytic: the paper's eqs. 8-9 (infinite-medium diffusion with the local properties). Distributed runs gather the medium and the source on every rank and repeat the solve there (8 bytes per grid point and field). Iterating to convergence gives the same answer from either guess.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Bootstrap" command="SetBootstrap" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <BooleanDomain name="bool" />
        <Documentation>Bootstrap the FCC iteration from the diffusion solve: the source carries the difference between the exact in-scattering of the diffusion solution along each lattice step and what the update gathers, so that the iteration converges to diffusion plus a correction whose discretisation error is the update's. Off by default: with the current (midpoint) update the correction's far field decays too slowly and the result is less accurate than the diffusion solve alone on the 9 thick reference scenes (docs/Accuracy.md).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Backend" command="SetBackend" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="CPU" />
          <Entry value="2" text="OpenCL" />
          <Entry value="3" text="CUDA" />
        </EnumerationDomain>
        <Documentation>Where the computation runs. Auto takes CUDA when an NVIDIA GPU is usable, else OpenCL on a GPU or accelerator (not an OpenCL device that is the host CPU, such as PoCL: the CPU backend is faster), else the multithreaded CPU; the choice is written to the field data. A backend that is not available falls back with a warning.</Documentation>
      </IntVectorProperty>
      <PropertyGroup label="Main light" panel_widget="InteractiveHandle">
        <Property function="WorldPosition" name="LightPosition" />
        <Property function="Input" name="Input" />
      </PropertyGroup>
      <Hints>
        <ShowInMenu category="Radiative Transfer" />
      </Hints>
    </SourceProxy>

    <!-- ................................................................... FCCIteration -->
    <SourceProxy name="RTEFCCIteration" class="vtkRTEFCCIteration" label="RTE FCC Iteration">
      <Documentation short_help="Refine the media term by iterating the discretised transfer equation on the FCC lattice."
                     long_help="Second stage: Jacobi iteration of the paper's eq. 10 on a face-centred cubic lattice with 12 neighbour directions.">
        Each iteration updates the media radiance of every lattice point in the 12 FCC
        directions from its upstream neighbours: L = (1 - alpha) I + alpha a S + Q, with the
        opacity alpha = 1 - exp(-sigma_t Delta) over the neighbour distance Delta, the in-scattered
        radiance S through the discretised phase function (energy conserving, mean cosine kept)
        and the source Q; no media radiance enters from outside (vacuum boundary). Stops after
        NumberOfIterations or when the relative residual falls to Tolerance. Output port 0: the
        solution (MediaRadiance, MediaFluence, TotalFluence in physical units; IterationsRun,
        FinalResidual, StopReason and the energy balance in field data). Output port 1: the
        convergence table, for a line chart view.
      </Documentation>
      <InputProperty name="Input" command="SetInputConnection">
        <ProxyGroupDomain name="groups">
          <Group name="sources" />
          <Group name="filters" />
        </ProxyGroupDomain>
        <DataTypeDomain name="input_type">
          <DataType value="vtkImageData" />
        </DataTypeDomain>
        <Documentation>The output of RTE Initial Approximation (or of another RTE FCC Iteration, which is then continued).</Documentation>
      </InputProperty>
      <IntVectorProperty name="NumberOfIterations" command="SetNumberOfIterations" number_of_elements="1" default_values="200">
        <IntRangeDomain name="range" min="0" max="10000" />
        <Documentation>Upper limit of Jacobi iterations. Light moves one lattice step per iteration, so a grid of n points across needs at least about n iterations to converge from a poor guess.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="Tolerance" command="SetTolerance" number_of_elements="1" default_values="1e-4">
        <DoubleRangeDomain name="range" min="0" max="1" />
        <Documentation>Stop when the relative residual ||L_k - L_k-1||_1 / ||L_k||_1 is at most this; 0 runs all NumberOfIterations.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="TimeLimit" command="SetTimeLimit" number_of_elements="1" default_values="0">
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Stop iterating after this many seconds, at the next residual, and keep the solution so far (the field data StopReason says TimeLimit). When the filter runs again with the same input and options (after TimeLimit or NumberOfIterations was changed), it continues that run where it stopped. 0: no limit. For pvbatch scripts and servers that must answer within a budget. Every stage of the suite also stops within about a second on the GUI's abort button (builtin session), on VTK's abort flag and on Ctrl-C (SIGINT) in a pvbatch or pvpython terminal, failing as aborted; docs/Robustness.md says what happens next.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="UseAccuracyPreset" command="SetUseAccuracyPreset" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <BooleanDomain name="bool" />
        <Documentation>When the input comes from an Initial Approximation whose Accuracy is a preset (not Custom), use the preset's tolerance and iteration limit instead of NumberOfIterations and Tolerance. The field data (IterationLimit, ToleranceUsed, IterationLimitsFrom) says which were used.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="StartFrom" command="SetStartFrom" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="Initial approximation" />
        </EnumerationDomain>
        <Documentation>Where the iteration starts. Auto: raising NumberOfIterations from N to N + M continues the previous run (M more iterations, the convergence table goes on); a changed input on the same lattice with the same number of lights (a moved light, an edited medium) starts from the previous solution, which the fixed point does not depend on and which is usually closer than the initial approximation; otherwise from the input's media term. Initial approximation: always start from the input's media term. The field data StartedFrom says which applied.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="OutputRadiance" command="SetOutputRadiance" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <BooleanDomain name="bool" />
        <Documentation>Keep the 12-direction arrays MediaRadiance and Source in the output (default). RTE Volume Render's media term reads MediaRadiance. Off: fluence only (MediaFluence, TotalFluence, DirectFluence and the medium), which saves 48 bytes per point of memory (the solution's own MediaRadiance array) and 96 bytes per point of data in a written file (128 in inline-binary base64); the field data RadianceOmitted says so (docs/Memory.md).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="HaloExchangePeriod" command="SetHaloExchangePeriod" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <IntRangeDomain name="range" min="1" max="64" />
        <Documentation>Distributed runs: exchange the slab boundary layers with the neighbouring ranks every K iterations (the paper's trade of convergence speed for communication). No effect on one rank.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="InScatterQuadrature" command="SetInScatterQuadrature" number_of_elements="1" default_values="2" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Midpoint" />
          <Entry value="1" text="Upstream (paper)" />
          <Entry value="2" text="Thick step" />
        </EnumerationDomain>
        <Documentation>How the in-scattering along a lattice step is evaluated, from M = w I + (1 - w) L (I the incoming radiance, L the point's own). Thick step (default): w depends on the step's optical depth tau, 1/2 - tau/6 for thin steps (the midpoint rule) down to 2/tau^2 for thick ones, so that the update's diffusion limit does not depend on tau; the isotropic part of the point's coupling to itself is solved at each point. At 7 mean free paths per step the midpoint rule decays at 0.3x the exact rate; the thick-step rule at 0.88-0.98x (docs/Accuracy.md, "Optically thick steps"). Midpoint: w = 1/2 (second order in thin steps). Upstream: w = 1, the paper's eq. 10 (first order). The bootstrap (RTE Initial Approximation) assumes the default.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="StoppingTest" command="SetStoppingTest" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Global" />
          <Entry value="1" text="Decades" />
        </EnumerationDomain>
        <Documentation>When the iteration stops. Decades (default): once the relative L1 residual of the whole grid is at most Tolerance, also the mean radiance's change per sweep, relative to its size, in each of the 6 decades of magnitude below the brightest: the dim far field converges too. On the 11 Monte Carlo scenes two different starting guesses then agree to 1e-5 on average in every decade (Global: up to 1.5 % in the sixth decade, 4.9 % at worst), for 1.0-1.9x the iterations (docs/Accuracy.md, "The stopping test and the far field"). Global: the grid's residual alone, which the bright region around a light dominates. The field data StoppingTest and DecadeResidual, and the convergence table's DecadeResidual column (-1 where it was not measured), say what was applied.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Acceleration" command="SetAcceleration" number_of_elements="1" default_values="2" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Off" />
          <Entry value="1" text="Diffusion synthetic" />
          <Entry value="2" text="Auto" />
        </EnumerationDomain>
        <Documentation>Diffusion synthetic acceleration: after each sweep the isotropic part of the change is corrected by a diffusion solve with the lattice's own diffusion operator, in the cells whose lattice step is thick and scattering (opacity x albedo x (1 - g) at least 0.3; thin media and forward scattering, g above about 0.6, get no correction). At albedo 0.99 on 64^3 it converges in 17 iterations instead of 450 (tolerance 1e-5, 16x less time to the same error on the CPU; docs/Acceleration.md). Auto: on when at least 1 % of the medium gets the correction and is slow for plain sweeps (opacity x (1 - albedo) at most 0.2): on the CPU backend (solved on the host's threads) and on one-rank OpenCL (solved on the device, next to the radiance); on CUDA the same device-side solve is used with Diffusion synthetic, and Auto leaves it off (it ran on an H200, but its set-up on the host cost more than the sweeps it saved, docs/Acceleration.md); off on grids of more than 128^3 points (there the correction grows again after 16-20 corrections and the safeguard turns it off); off on OpenCL/CUDA slabs, where the correction is solved on the host and moves the radiance through it layer by layer every corrected sweep (choose Diffusion synthetic to force it). On slabs the correction follows the last sweep before each halo exchange, with the change gathered over the ranks. The correction needs about 128 bytes per point of device memory on a GPU. The field data Acceleration and AccelerationNote say what ran; the convergence table's Accelerated column marks the corrected iterations.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Backend" command="SetBackend" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="CPU" />
          <Entry value="2" text="OpenCL" />
          <Entry value="3" text="CUDA" />
        </EnumerationDomain>
        <Documentation>Where the iteration runs (see RTE Initial Approximation's Backend).</Documentation>
      </IntVectorProperty>
      <OutputPort name="Solution" index="0" />
      <OutputPort name="Convergence" index="1" />
      <Hints>
        <ShowInMenu category="Radiative Transfer" />
      </Hints>
    </SourceProxy>

    <!-- ................................................................... VolumeRender -->
    <SourceProxy name="RTEVolumeRender" class="vtkRTEVolumeRender" label="RTE Volume Render">
      <Documentation short_help="Ray cast the solution into an image with alpha blending."
                     long_help="Third stage: renders the radiance that reaches a camera through the medium.">
        Along each eye ray, front to back, every step adds the light scattered towards the eye
        (single scattering of the direct term from each light, exact in distance and through the
        Henyey-Greenstein phase function, plus the media term through the same discretised phase
        function the iteration used), weighted by the transmittance from the eye and by the
        step's opacity 1 - exp(-sigma_t h). Output: a 2D image with Radiance (physical units),
        Opacity and Color (tone mapped 8-bit RGB). Show it in a render view (Color with Map
        Scalars off) and save it with File > Save Screenshot, or save the data as PNG.
      </Documentation>
      <InputProperty name="Input" command="SetInputConnection">
        <ProxyGroupDomain name="groups">
          <Group name="sources" />
          <Group name="filters" />
        </ProxyGroupDomain>
        <DataTypeDomain name="input_type">
          <DataType value="vtkImageData" />
        </DataTypeDomain>
        <Documentation>The output of RTE FCC Iteration (or of RTE Initial Approximation, which renders the initial guess).</Documentation>
      </InputProperty>
      <IntVectorProperty name="CameraMode" command="SetCameraMode" number_of_elements="1" default_values="0">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="Custom" />
        </EnumerationDomain>
        <Documentation>Auto looks at the volume's centre from ViewDirection and fits its bounds; Custom uses CameraPosition, CameraFocalPoint and CameraViewUp.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="ViewDirection" command="SetViewDirection" number_of_elements="3" default_values="1 -1.4 0.9">
        <Documentation>Auto camera: direction from the volume's centre towards the camera.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="CameraMode" value="0" /></Hints>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="CameraPosition" command="SetCameraPosition" number_of_elements="3" default_values="0 0 1">
        <Documentation>Custom camera: eye position in world coordinates.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="CameraMode" value="1" /></Hints>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="CameraFocalPoint" command="SetCameraFocalPoint" number_of_elements="3" default_values="0 0 0">
        <Documentation>Custom camera: the point looked at, in world coordinates.</Documentation>
        <Hints><PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="CameraMode" value="1" /></Hints>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="CameraViewUp" command="SetCameraViewUp" number_of_elements="3" default_values="0 0 1">
        <Documentation>Up direction of the image (both camera modes).</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="CameraViewAngle" command="SetCameraViewAngle" number_of_elements="1" default_values="30">
        <DoubleRangeDomain name="range" min="1" max="179" />
        <Documentation>Vertical view angle in degrees (perspective projection).</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="CameraParallelProjection" command="SetCameraParallelProjection" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <BooleanDomain name="bool" />
        <Documentation>Use a parallel (orthographic) projection.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="CameraParallelScale" command="SetCameraParallelScale" number_of_elements="1" default_values="1" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Custom parallel camera: half the image height in world units (Auto fits the bounds).</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="ImageResolution" command="SetImageResolution" number_of_elements="2" default_values="512 512">
        <IntRangeDomain name="range" min="1 1" max="16384 16384" />
        <Documentation>Width and height of the image in pixels.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="SampleDistance" command="SetSampleDistance" number_of_elements="1" default_values="0.5" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0.01" max="8" />
        <Documentation>Distance between samples along a ray, in units of the smallest grid spacing (at least 0.001).</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="IncludeMediaTerm" command="SetIncludeMediaTerm" number_of_elements="1" default_values="1">
        <BooleanDomain name="bool" />
        <Documentation>Include the media term (multiply scattered light). Off renders single scattering of the direct term only.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="Exposure" command="SetExposure" number_of_elements="1" default_values="0">
        <DoubleRangeDomain name="range" min="0" />
        <Documentation>Tone mapping of Color: (Exposure * Radiance)^(1/Gamma), clipped to white for display only (Radiance keeps the physical values). 0 picks the exposure that maps the 99.5th percentile to white; the value used is in the field data.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="Gamma" command="SetGamma" number_of_elements="1" default_values="2.2" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0.1" max="5" />
        <Documentation>Display gamma of Color.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="Backend" command="SetBackend" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="CPU" />
          <Entry value="2" text="OpenCL" />
          <Entry value="3" text="CUDA" />
        </EnumerationDomain>
        <Documentation>Where the ray casting runs (see RTE Initial Approximation's Backend).</Documentation>
      </IntVectorProperty>
      <Hints>
        <ShowInMenu category="Radiative Transfer" />
      </Hints>
    </SourceProxy>
  </ProxyGroup>
  <!-- The "RTE Volume" representation of the render view (Plugin/Representation). -->
  <ProxyGroup name="representations">
    <RepresentationProxy name="RTEVolumeRepresentation" class="vtkRTEVolumeRepresentation"
                         processes="client|dataserver|renderserver" si_class="vtkSIProxy">
      <Documentation short_help="The radiative transfer solution rendered at the view's camera.">
        Renders the output of RTE FCC Iteration (or RTE Initial Approximation) with this suite's
        renderer, the physics of RTE Volume Render, at the render view's camera and size, every
        frame: orbit the view and the physically based image follows. It is drawn over the other
        representations of the view (not depth-correct). On a pvserver or under mpirun each rank
        renders its slab and the partial images are composited before the tone mapping, so the
        frame equals the one-rank frame; there other geometry inside the medium's footprint shows
        in front of it or not at all, by the ranks' order.
      </Documentation>
      <InputProperty name="Input" command="SetInputConnection">
        <DataTypeDomain name="input_type">
          <DataType value="vtkImageData" />
        </DataTypeDomain>
        <Documentation>The solution to render.</Documentation>
      </InputProperty>
      <IntVectorProperty name="Visibility" command="SetVisibility" default_values="1" number_of_elements="1">
        <BooleanDomain name="bool" />
        <Documentation>Whether the representation is drawn.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="RTEExposure" label="Exposure" command="SetExposure" number_of_elements="1" default_values="0.0">
        <DoubleRangeDomain name="range" min="0.0" />
        <Documentation>Tone mapping: (Exposure x radiance)^(1/Gamma). 0: automatic, so that the 99.5th percentile of each frame's radiance maps to white (the brightness then changes as the view moves; set a value to keep it).</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="RTEGamma" label="Gamma" command="SetGamma" number_of_elements="1" default_values="2.2">
        <DoubleRangeDomain name="range" min="0.01" />
        <Documentation>Display gamma of the tone mapping.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="RTESampleDistance" label="Sample Distance" command="SetSampleDistance" number_of_elements="1" default_values="0.5">
        <DoubleRangeDomain name="range" min="0.001" />
        <Documentation>Distance between samples along a ray, in units of the smallest spacing (RTE Volume Render's SampleDistance). Larger is faster while orbiting.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="RTEIncludeMediaTerm" label="Include Media Term" command="SetIncludeMediaTerm" number_of_elements="1" default_values="1">
        <BooleanDomain name="bool" />
        <Documentation>Include the media term (multiple scattering); off shows the direct term's single scattering only.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="RTEBackend" label="Backend" command="SetBackend" number_of_elements="1" default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="Auto" />
          <Entry value="1" text="CPU" />
          <Entry value="2" text="OpenCL" />
          <Entry value="3" text="CUDA" />
        </EnumerationDomain>
        <Documentation>Where the image is made (as RTE Volume Render's Backend).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="RTEInteractiveSubsample" label="Interactive Subsample" command="SetInteractiveSubsample" number_of_elements="1" default_values="2">
        <IntRangeDomain name="range" min="1" max="16" />
        <Documentation>While the camera is dragged (ParaView's interactive renders), frames are made at 1/this of the view's width and height and drawn scaled up, so orbiting stays responsive; the still frame when the mouse is released has every pixel. 1: every frame at full resolution.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="RTELastImageSize" command="GetLastImageSize" information_only="1" number_of_elements="2" default_values="0 0">
        <SimpleIntInformationHelper />
        <Documentation>Width and height in pixels of the image last drawn.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="RTEFramesMade" command="GetFramesMade" information_only="1" number_of_elements="1" default_values="0">
        <SimpleIntInformationHelper />
        <Documentation>Images made so far (a render at an unchanged camera, view size and input reuses the last one).</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="RTELastFrameSeconds" command="GetLastFrameSeconds" information_only="1" number_of_elements="1" default_values="0">
        <SimpleDoubleInformationHelper />
        <Documentation>Seconds the last render spent making its image (0 when it reused the previous one).</Documentation>
      </DoubleVectorProperty>
    </RepresentationProxy>
    <Extension name="UniformGridRepresentation">
      <RepresentationType subproxy="RTEVolumeRepresentation" text="RTE Volume" />
      <SubProxy>
        <Proxy name="RTEVolumeRepresentation" proxygroup="representations" proxyname="RTEVolumeRepresentation" />
        <ShareProperties subproxy="SurfaceRepresentation">
          <Exception name="Input" />
          <Exception name="Visibility" />
        </ShareProperties>
        <ExposedProperties>
          <PropertyGroup label="RTE Volume">
            <Property name="RTEExposure" />
            <Property name="RTEGamma" />
            <Property name="RTESampleDistance" />
            <Property name="RTEIncludeMediaTerm" />
            <Property name="RTEInteractiveSubsample" />
            <Property name="RTEBackend" />
            <Property name="RTEFramesMade" />
            <Property name="RTELastImageSize" />
            <Property name="RTELastFrameSeconds" />
            <Hints>
              <PropertyWidgetDecorator type="GenericDecorator" mode="visibility" property="Representation" value="RTE Volume" />
            </Hints>
          </PropertyGroup>
        </ExposedProperties>
      </SubProxy>
    </Extension>
  </ProxyGroup>
</ServerManagerConfiguration>
