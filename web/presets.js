// Presets: a few key measurements, placed by standard deviations from the chosen model's
// population mean, the rest left to the model's prediction. Defining them relative to the
// population keeps them meaningful for either sex and for any future model.

export const kPresets = [
  {
    id: "average",
    title: "Average",
    description: "the population mean of the key measurements",
    z: {
      stature: 0,
      chest_circumference: 0,
      waist_circumference: 0,
      hip_circumference: 0,
      body_mass: 0,
    },
  },
  {
    id: "petite",
    title: "Petite",
    description: "short and slim",
    z: {
      stature: -1.6,
      chest_circumference: -1,
      waist_circumference: -1,
      hip_circumference: -1,
      body_mass: -1.2,
    },
  },
  {
    id: "tall",
    title: "Tall",
    description: "tall, average build",
    z: {
      stature: 1.8,
      chest_circumference: 0.4,
      waist_circumference: 0.2,
      hip_circumference: 0.4,
      body_mass: 0.9,
    },
  },
  {
    id: "athletic",
    title: "Athletic",
    description: "broad shoulders and chest, slim waist",
    z: {
      stature: 0.5,
      shoulder_circumference: 1.6,
      chest_circumference: 1.3,
      waist_circumference: -0.6,
      hip_circumference: 0,
      body_mass: 0.6,
    },
  },
  {
    id: "plus",
    title: "Plus size",
    description: "full figure",
    z: {
      stature: 0,
      chest_circumference: 2,
      waist_circumference: 2.2,
      hip_circumference: 2,
      body_mass: 2.2,
    },
  },
];

export const kDefaultPreset = "average";

/**
 * The values (model units) a preset sets for a model's measurements (the model's `measurements`
 * array); measurements the model lacks are skipped.
 */
export function presetValues(presetId, measurements) {
  const preset = kPresets.find((p) => p.id === presetId) ?? kPresets[0];
  const values = {};
  for (const m of measurements) {
    const z = preset.z[m.name];
    if (z !== undefined) values[m.name] = m.populationMean + z * m.populationSd;
  }
  return values;
}
